//! Fleet missions with windows made to fail: the separation invariant of
//! `planner::fleet` must hold whatever fails. Checked here by a sampled
//! verifier written apart from the planner's exact one (`keepout`): every
//! pair's aligned segments, flown and committed (laps repeated over their
//! common period and one more), sampled densely and refined by golden
//! section around the lowest sample.

use planner::fleet::{plan_fleet_mission, FleetAircraft, FleetMission, MemberStatus};
use planner::horizon::{PlannerConfig, Segment};
use planner::scenario::Scenario;
use planner::{ObstacleField, QuadBezier, Vec2};

const SEPARATION: f64 = 10.0;

/// Slot k of an aircraft's timeline (flown, then committed with its lap
/// repeating), from mission time `t0`.
struct Line {
    t0: f64,
    curves: Vec<QuadBezier>,
    lap: usize,
}

impl Line {
    fn at(&self, k: i64) -> Option<QuadBezier> {
        let n = self.curves.len() as i64;
        if k < 0 {
            return None;
        }
        if k < n {
            return Some(self.curves[k as usize]);
        }
        if self.lap == 0 {
            return None;
        }
        let lap = self.lap as i64;
        Some(self.curves[(n - lap + (k - n) % lap) as usize])
    }
}

fn line(flown: &[Segment], committed: &[Segment], lap: usize) -> Option<Line> {
    let first = flown.first().or(committed.first())?;
    let curves = flown.iter().chain(committed).map(|s| s.curve).collect();
    Some(Line {
        t0: first.start_time,
        curves,
        lap: if committed.is_empty() { 0 } else { lap },
    })
}

/// Least distance of two curves flown over the same second, by 400 samples
/// and a golden-section refinement around the lowest.
fn sampled_min(a: &QuadBezier, b: &QuadBezier) -> f64 {
    let d = |s: f64| (a.point(s) - b.point(s)).norm();
    let n = 400;
    let (best_i, _) = (0..=n)
        .map(|i| (i, d(i as f64 / n as f64)))
        .min_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap();
    let (mut lo, mut hi) = (
        (best_i as f64 - 1.0).max(0.0) / n as f64,
        (best_i as f64 + 1.0).min(n as f64) / n as f64,
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..60 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if d(x1) < d(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    d(0.5 * (lo + hi)).min(d(best_i as f64 / n as f64))
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The least distance between two timelines while both fly.
fn pair_min(a: &Line, b: &Line) -> f64 {
    let off = (b.t0 - a.t0).round() as i64; // slot k of a is slot k - off of b
    let end = match (a.lap, b.lap) {
        (0, _) => a.curves.len() as i64,
        (_, 0) => b.curves.len() as i64 + off,
        (la, lb) => {
            let lap_start =
                ((a.curves.len() - la) as i64).max(b.curves.len() as i64 - lb as i64 + off);
            lap_start + 2 * (la * lb / gcd(la, lb)) as i64
        }
    };
    (off.max(0)..end)
        .filter_map(|k| Some(sampled_min(&a.at(k)?, &b.at(k - off)?)))
        .fold(f64::INFINITY, f64::min)
}

fn swap(n: usize, radius: f64) -> Vec<(Vec2, Vec2)> {
    (0..n)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let p = Vec2::new(a.cos(), a.sin()) * radius;
            (p, -p)
        })
        .collect()
}

fn mission(pairs: &[(Vec2, Vec2)], field: ObstacleField) -> FleetMission {
    FleetMission {
        aircraft: pairs
            .iter()
            .enumerate()
            .map(|(i, &(start, goal))| FleetAircraft {
                start,
                start_velocity: None,
                goal,
                priority: (i % 3) as i64,
                altitude: None,
                config: PlannerConfig::default(),
                waypoints: Vec::new(),
            })
            .collect(),
        field,
        separation: SEPARATION,
        max_steps: None,
    }
}

/// Flies `m` with `fails`, then checks every pair by the sampled verifier
/// and that no aircraft was left without a safe plan; the count of windows
/// that failed and flew on instead.
fn separated_under_failures(m: &FleetMission, fails: &dyn Fn(usize, usize) -> bool) -> usize {
    let result = plan_fleet_mission(m, None, fails).expect("valid fleet");
    let lines: Vec<Option<Line>> = result
        .members
        .iter()
        .map(|r| line(&r.segments, &r.backup, r.backup_lap))
        .collect();
    for a in 0..lines.len() {
        for b in a + 1..lines.len() {
            if let (Some(la), Some(lb)) = (&lines[a], &lines[b]) {
                let d = pair_min(la, lb);
                assert!(
                    d >= SEPARATION - 1e-6,
                    "aircraft {a} and {b} came within {d} m"
                );
            }
        }
    }
    for (i, r) in result.members.iter().enumerate() {
        assert!(
            !matches!(
                r.status,
                MemberStatus::NoSafePlan | MemberStatus::NotDeparted
            ),
            "aircraft {i}: {:?} {:?}",
            r.status,
            r.reason
        );
    }
    result.members.iter().map(|r| r.flew_on).sum()
}

#[test]
fn a_swap_stays_separated_when_a_third_of_the_windows_fail() {
    let m = mission(&swap(8, 100.0), ObstacleField::default());
    let flew_on = separated_under_failures(&m, &|step, i| step > 0 && (step + i) % 3 == 0);
    assert!(
        flew_on > 10,
        "the injected failures were flown on: {flew_on}"
    );
}

#[test]
fn a_swap_stays_separated_when_every_window_of_a_step_fails() {
    let m = mission(&swap(12, 120.0), ObstacleField::default());
    let flew_on = separated_under_failures(&m, &|step, _| (4..=6).contains(&step) || step == 9);
    assert!(
        flew_on >= 12 * 4,
        "every aircraft flew on in each failed step: {flew_on}"
    );
}

#[test]
fn crossings_among_statics_stay_separated_when_high_priority_windows_fail() {
    let field = Scenario::paper_random(7).field();
    let ring = swap(10, 75.0);
    let centre = Vec2::new(50.0, 50.0);
    let pairs: Vec<(Vec2, Vec2)> = ring
        .iter()
        .enumerate()
        .map(|(i, &(s, _))| (centre + s, centre + ring[(i * 3 + 5) % 10].0))
        .collect();
    let m = mission(&pairs, field);
    // Priority 2 (every third aircraft) fails every other step.
    separated_under_failures(&m, &|step, i| i % 3 == 2 && step % 2 == 1);
}

/// A goal inside a closed ring of circles: no way in, so a mission stalls
/// and holds.
fn walled_in_goal() -> Scenario {
    let mut s = Scenario {
        goal: [80.0, 80.0],
        ..Scenario::default()
    };
    s.static_obstacles = (0..28)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 28.0;
            planner::scenario::StaticObstacleDoc {
                center: [80.0 + 16.0 * a.cos(), 80.0 + 16.0 * a.sin()],
                radius: 2.5,
            }
        })
        .collect();
    s
}

/// A fleet of one ends as a single mission does: the same corridor
/// re-routing and stall rule (its guide knows every shared static obstacle
/// from the start, where a single mission's knows what it has seen), so it
/// arrives on open fields, out of the trap set and through a narrow gap,
/// and holds before a goal it cannot reach.
#[test]
fn a_fleet_of_one_ends_as_the_single_mission_does() {
    let mut scenarios: Vec<Scenario> = (1..=4).map(Scenario::paper_random).collect();
    scenarios.extend(Scenario::trap_set());
    scenarios.push(Scenario::wall_with_gap(4.0));
    scenarios.push(walled_in_goal());
    let mut holding = 0;
    for (k, s) in scenarios.iter().enumerate() {
        let single = s.mission();
        let alone = planner::mission::plan_mission(&single, None).expect("valid mission");
        let fleet = FleetMission {
            aircraft: vec![FleetAircraft {
                start: single.start,
                start_velocity: single.start_velocity,
                goal: single.goal,
                priority: 0,
                altitude: None,
                config: single.config,
                waypoints: single.waypoints.clone(),
            }],
            field: single.field.clone(),
            separation: SEPARATION,
            max_steps: Some(single.step_budget()),
        };
        let member = plan_fleet_mission(&fleet, None, &|_, _| false)
            .expect("valid fleet")
            .members
            .remove(0);
        let expected = match alone.status {
            planner::mission::MissionStatus::ReachedGoal => MemberStatus::ReachedGoal,
            planner::mission::MissionStatus::Holding => MemberStatus::Holding,
            other => panic!("scenario {k}: the single mission ended {other:?}"),
        };
        holding += usize::from(expected == MemberStatus::Holding);
        assert_eq!(member.status, expected, "scenario {k}: {:?}", member.reason);
    }
    // The set must exercise the stall rule, not only arrivals.
    assert!(holding > 0, "no scenario ended holding");
}

#[test]
fn aircraft_fly_their_own_waypoint_routes_through_each_other_and_stay_separated() {
    // Four aircraft on a swap, each sent round a waypoint off its straight
    // line first, so that the routes cross away from the middle too.
    let mut m = mission(&swap(4, 90.0), ObstacleField::default());
    for a in &mut m.aircraft {
        let across = Vec2::new(-a.start.y, a.start.x) * 0.6;
        a.waypoints = vec![planner::waypoint::Waypoint {
            position: a.start * 0.3 + across,
            radius: 5.0,
        }];
    }
    separated_under_failures(&m, &|_, _| false);
    let result = plan_fleet_mission(&m, None, &|_, _| false).expect("valid fleet");
    for (a, r) in m.aircraft.iter().zip(&result.members) {
        assert_eq!(r.status, MemberStatus::ReachedGoal, "{:?}", r.reason);
        let w = a.waypoints[0];
        let closest = r
            .segments
            .iter()
            .flat_map(|s| (0..=2000).map(move |k| s.curve.point(k as f64 / 2000.0)))
            .map(|p| (p - w.position).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(closest <= w.radius, "waypoint missed by {closest} m");
        assert_eq!(r.waypoints_passed.len(), 1);
    }
}

/// An aircraft that cannot depart (its field of view too small to hold a
/// backup), with nothing in the field that moves and no aircraft in its way,
/// ends `no_safe_plan` at its first step, as the single mission does: its
/// window would be refused at every step. A moving obstacle anywhere in the
/// field may change its sky, so then it waits.
#[test]
fn an_aircraft_that_can_never_depart_ends_at_once_unless_something_moves() {
    let config = PlannerConfig {
        field_of_view: Some(1.0),
        ..PlannerConfig::default()
    };
    let fleet = |field: ObstacleField| FleetMission {
        aircraft: vec![FleetAircraft {
            start: Vec2::new(0.0, 0.0),
            start_velocity: None,
            goal: Vec2::new(100.0, 100.0),
            priority: 0,
            altitude: None,
            config,
            waypoints: Vec::new(),
        }],
        field,
        separation: SEPARATION,
        max_steps: Some(5),
    };
    let still = plan_fleet_mission(&fleet(ObstacleField::new(&[], &[])), None, &|_, _| false)
        .expect("valid fleet");
    assert_eq!(still.steps.len(), 1);
    let member = &still.members[0];
    assert_eq!(member.status, MemberStatus::NoSafePlan);
    assert!(
        member
            .reason
            .as_deref()
            .is_some_and(|r| r.contains("cannot depart")),
        "{:?}",
        member.reason
    );
    let mover = planner::Obstacle::moving(Vec2::new(500.0, 500.0), 5.0, Vec2::new(1.0, 0.0));
    let moving = plan_fleet_mission(&fleet(ObstacleField::new(&[], &[mover])), None, &|_, _| {
        false
    })
    .expect("valid fleet");
    assert_eq!(moving.steps.len(), 5);
    assert_eq!(moving.members[0].status, MemberStatus::NotDeparted);
    // An injected failure is not the field's doing: the aircraft waits
    // through the two injected steps, and ends at the first real refusal.
    let injected = plan_fleet_mission(&fleet(ObstacleField::new(&[], &[])), None, &|s, _| s < 2)
        .expect("valid fleet");
    assert_eq!(injected.steps.len(), 3);
    assert_eq!(injected.members[0].status, MemberStatus::NoSafePlan);
}
