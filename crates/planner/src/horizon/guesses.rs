//! A window's starting guesses, in the order they are solved: the warm
//! start, the guide-following and goal-directed guesses and the paper's two
//! curving ones; then the rescues, a fan of headings and the turn-backs.
//! Each is a valid C1 chain from the window's start, built by steering.

use super::{PlannerConfig, Segment, StartKind};
use crate::bezier::{QuadBezier, Vec2};
use crate::objectives::Objective;
use crate::scp::WindowProblem;

fn angle_of(v: &Vec2) -> f64 {
    v.y.atan2(v.x)
}

fn unit(angle: f64) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI
}

/// A guess built by steering: each segment's end tangent turns toward
/// `target(i)` by at most `max_turn`.
fn steer(
    problem: &WindowProblem,
    target: &dyn Fn(usize, Vec2) -> f64,
    length: f64,
    max_turn: f64,
) -> Vec<QuadBezier> {
    let first_heading = || target(0, problem.start);
    chain_by_turns(problem, length, &first_heading, &mut |i, p1, heading| {
        wrap(target(i, p1) - heading).clamp(-max_turn, max_turn)
    })
}

/// A chain whose segment i turns its end tangent by `turn(i, P1, heading)`
/// from the incoming heading, with the chain's C1 rule deciding the middle
/// control points, so the guess is a valid chain by construction. Each
/// segment of `length` is split between its legs so that neither is under
/// 30% of it. Without a start velocity the chain sets off along
/// `first_heading()`, only then evaluated.
fn chain_by_turns(
    problem: &WindowProblem,
    length: f64,
    first_heading: &dyn Fn() -> f64,
    turn: &mut dyn FnMut(usize, Vec2, f64) -> f64,
) -> Vec<QuadBezier> {
    let mut p0 = problem.start;
    let mut d_prev = problem
        .start_tangent
        .unwrap_or_else(|| unit(first_heading()) * (0.5 * length));
    let mut out = Vec::with_capacity(problem.total_segments());
    for i in 0..problem.total_segments() {
        let heading = angle_of(&d_prev);
        let p1 = p0 + d_prev;
        let half = (length - d_prev.norm()).clamp(0.3 * length, 0.7 * length);
        let d = unit(heading + turn(i, p1, heading)) * half;
        let p2 = p1 + d;
        out.push(QuadBezier::new(p0, p1, p2));
        p0 = p2;
        d_prev = d;
    }
    out
}

/// The segment length the objective prefers when nothing is in the way.
fn cruise_length(config: &PlannerConfig) -> f64 {
    let l = &config.limits;
    let mid = 0.5 * (l.min_length + l.max_length);
    let preferred = match config.objective {
        Objective::Length => mid,
        Objective::Time => l.max_length,
        Objective::Energy => config.aircraft.optimal_cruise().0 * l.segment_time,
    };
    preferred.clamp(
        l.min_length + 0.05 * (l.max_length - l.min_length),
        l.max_length - 0.05 * (l.max_length - l.min_length),
    )
}

/// A starting guess: where it came from and its decision vector.
type Guess = (StartKind, Vec<f64>);

/// The starts of a window that ends at the goal, in the order solved: the
/// regular guesses, the warm start yielding to the goal-directed one.
pub(super) fn arriving(
    problem: &WindowProblem,
    config: &PlannerConfig,
    warm_start: Option<&[Segment]>,
) -> Vec<Guess> {
    let mut starts = guesses(problem, config, warm_start);
    warm_start_yields_to(StartKind::GoalDirected, problem, &mut starts);
    starts
}

/// The starts of a receding window, in the order solved: the regular
/// guesses, the warm start yielding to the guide-following one.
pub(super) fn receding(
    problem: &WindowProblem,
    config: &PlannerConfig,
    warm_start: Option<&[Segment]>,
) -> Vec<Guess> {
    let mut starts = guesses(problem, config, warm_start);
    warm_start_yields_to(StartKind::Guide, problem, &mut starts);
    starts
}

/// The regular guesses in their order: the warm start, the guide-following
/// guess (receding windows with a guide), the goal-directed guess, then
/// the paper's two curving to either side.
fn guesses(
    problem: &WindowProblem,
    config: &PlannerConfig,
    warm_start: Option<&[Segment]>,
) -> Vec<Guess> {
    let goal_dir = reference_heading(problem);
    let l = guess_length(problem, config);
    let r = config.limits.min_turn_radius.max(1e-6);
    let max_turn = (l / (2.5 * r)).min(1.0);
    let mut out = Vec::new();
    if let Some(prev) = warm_start.filter(|p| !p.is_empty()) {
        out.push((
            StartKind::Previous,
            shifted_warm_start(problem, config, prev),
        ));
    }
    if let (Some(guide), false) = (problem.guide, problem.terminal) {
        let follow = steer(
            problem,
            &|_, p| {
                guide
                    .aim(p, l, 0.5 * r)
                    .map_or(goal_dir, |a| angle_of(&(a - p)))
            },
            l,
            max_turn,
        );
        out.push((StartKind::Guide, problem.decision_vector(&follow)));
    }
    let goal_directed = steer(problem, &|_, _| goal_dir, l, max_turn);
    out.push((
        StartKind::GoalDirected,
        problem.decision_vector(&goal_directed),
    ));
    let quarter = std::f64::consts::FRAC_PI_4;
    let m = problem.segments as f64;
    for (kind, side) in [(StartKind::CurveRight, -1.0), (StartKind::CurveLeft, 1.0)] {
        let c = steer(
            problem,
            &|i, _| goal_dir + side * quarter * (i as f64 + 1.0) / m,
            l,
            max_turn,
        );
        out.push((kind, problem.decision_vector(&c)));
    }
    out
}

/// The segment length the steered guesses are laid out with.
fn guess_length(problem: &WindowProblem, config: &PlannerConfig) -> f64 {
    // An arriving window's chain ends at the goal: its guesses split the
    // distance left rather than cruise (near ℓ_max for time), which would
    // lay 44 m of guess toward a goal 31 m away and leave the SCP to shrink
    // every segment (measured: most of the costly arriving windows).
    if problem.terminal {
        let lim = &config.limits;
        let span = lim.max_length - lim.min_length;
        ((problem.goal - problem.start).norm() / problem.segments as f64)
            .clamp(lim.min_length + 0.05 * span, lim.max_length - 0.05 * span)
    } else {
        cruise_length(config)
    }
}

/// The previous window's look-ahead from the current start, cut to this
/// window's segments or lengthened by segments toward the goal (the guide's
/// waypoint) at cruise length; an arriving window's ends at the goal.
fn shifted_warm_start(
    problem: &WindowProblem,
    config: &PlannerConfig,
    prev: &[Segment],
) -> Vec<f64> {
    let mut curves: Vec<QuadBezier> = prev.iter().map(|s| s.curve).collect();
    curves[0].p[0] = problem.start;
    curves.truncate(problem.total_segments());
    while curves.len() < problem.total_segments() {
        let last = *curves.last().expect("at least one segment");
        let p0 = last.p[2];
        let p1 = p0 * 2.0 - last.p[1];
        let p2 = p0 + unit(heading_from(problem, p0)) * cruise_length(config);
        curves.push(QuadBezier::new(p0, p1, p2));
    }
    if problem.terminal {
        curves.last_mut().expect("at least one segment").p[2] = problem.goal;
    }
    problem.decision_vector(&curves)
}

/// How far a guess is from meeting the limits (`Verdict::extent`).
fn violation_extent(problem: &WindowProblem, z: &[f64]) -> f64 {
    problem.verify(&problem.curves(z)).extent(&problem.limits)
}

/// The warm start gives way to the guide-following guess when it breaks the
/// limits by this much more (metres, `violation_extent`).
const WARM_START_YIELD: f64 = 0.5;

/// Puts `other` (the guide-following guess while receding, the goal-directed
/// one when arriving, each second in line) before the warm start when the
/// warm start is the further from feasible: its appended segment or a newly
/// seen obstacle can leave it far off, and a start that fails costs several
/// solves before the next is tried. Measured on the paper fields, the
/// receding rule cut solves per window at the same arrivals and shortened
/// the mean optimised length; putting whichever regular guess breaks the
/// limits least first arrived as often but flew worse paths.
fn warm_start_yields_to(other: StartKind, problem: &WindowProblem, starts: &mut [Guess]) {
    if let [(StartKind::Previous, warm), (kind, z), ..] = starts {
        if *kind == other
            && violation_extent(problem, warm) > violation_extent(problem, z) + WARM_START_YIELD
        {
            starts.swap(0, 1);
        }
    }
}

/// The heading the paper's guesses are built around: the goal line, or with
/// a guide the line to its first waypoint.
fn reference_heading(problem: &WindowProblem) -> f64 {
    heading_from(problem, problem.start)
}

/// The heading from `p` toward the goal (arriving windows) or the guide's
/// first waypoint seen from `p`.
fn heading_from(problem: &WindowProblem, p: Vec2) -> f64 {
    let w = if problem.terminal {
        problem.goal
    } else {
        problem.to_go(p).waypoint
    };
    angle_of(&(w - p))
}

/// The rescue starts, solved when no regular one gave a feasible plan: a fan
/// of fixed heading offsets from the reference heading, each at cruise
/// length and just over ℓ_min, then the turn-back guesses.
pub(super) fn fan_guesses(problem: &WindowProblem, config: &PlannerConfig) -> Vec<Guess> {
    let goal_dir = reference_heading(problem);
    let r = config.limits.min_turn_radius.max(1e-6);
    let mut out = Vec::new();
    for offset in [
        0.4, -0.4, 0.8, -0.8, 1.2, -1.2, 1.7, -1.7, 2.3, -2.3, 2.9, -2.9,
    ] {
        for l in [cruise_length(config), config.limits.min_length * 1.02] {
            let max_turn = (l / (2.5 * r)).min(1.0);
            let c = steer(problem, &|_, _| goal_dir + offset, l, max_turn);
            out.push((StartKind::Fan(offset), problem.decision_vector(&c)));
        }
    }
    out.extend(turn_back_guesses(problem, config));
    out
}

/// The fan's guesses, those nearest to meeting the limits first (a stable
/// sort on `violation_extent`), for a window's own rescue: the fan is
/// searched for feasibility only, and a guess that starts nearer to it
/// needs fewer solves to get there, so the solve budget reaches more of the
/// rescues that can succeed. A carried-on rescue keeps the fixed order of
/// `fan_guesses`, which its cursor counts in.
pub(super) fn ranked_fan_guesses(problem: &WindowProblem, config: &PlannerConfig) -> Vec<Guess> {
    let mut keyed: Vec<(f64, Guess)> = fan_guesses(problem, config)
        .into_iter()
        .map(|g| (violation_extent(problem, &g.1), g))
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, g)| g).collect()
}

/// The largest turn θ one symmetric segment with legs `half_leg` can make
/// within `turn_radius`: its curvature peaks mid-segment at
/// sin(θ/2) / (h·cos²(θ/2)), which rises with θ.
fn tightest_turn(half_leg: f64, turn_radius: f64) -> f64 {
    let peak = |x: f64| x.sin() / (half_leg * x.cos().powi(2));
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2 - 1e-9);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if peak(mid) * turn_radius <= 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    2.0 * lo
}

/// Rescue guesses for a dead end seen too late to avoid: turn round to
/// either side as tightly as the limits allow, at once or after veering
/// 0.5 rad the other way first (a teardrop, which needs less width), at
/// 0.89 and 1.03 of the tightest symmetric turn (1.3 and 1.5 rad a segment
/// at the default limits; the SCP loosens the second where the unequal legs
/// of the first segment make it too tight). Those two rates rescued the most
/// in measurement: 0.9/1.0 and 1.0/1.1 each arrived less often on the
/// corridor missions below. The fan's guesses turn at most 1 rad a segment
/// at cruise length, a turn-round some 25 m wide: in many of the dead-end
/// corridors 20–36 m wide and deeper than the field of view, every window
/// that saw the end failed from them and the aircraft flew on into it. With
/// these, guided missions flew out of nearly every corridor 20–32 m wide and
/// 40–60 m deep (three objectives), and of a second set (20–36 m wide,
/// 50–70 m deep, turned up to ±0.3 rad from the straight line), far more
/// often than before.
fn turn_back_guesses(problem: &WindowProblem, config: &PlannerConfig) -> Vec<Guess> {
    let lim = &config.limits;
    let length = lim.min_length + 0.4 * (lim.max_length - lim.min_length);
    let tightest = tightest_turn(0.5 * length, lim.min_turn_radius.max(1e-6));
    let mut out = Vec::new();
    for rate in [0.89 * tightest, 1.03 * tightest] {
        for lead in [0.0, 0.5] {
            for side in [1.0, -1.0] {
                let c = turning_chain(problem, length, -side * lead, side * rate);
                out.push((
                    StartKind::TurnBack(side * rate),
                    problem.decision_vector(&c),
                ));
            }
        }
    }
    out
}

/// A chain that turns by `first` in its first segment, then by `rate` a
/// segment until its heading has reversed (turned π net in the direction of
/// `rate`), then flies straight.
fn turning_chain(problem: &WindowProblem, length: f64, first: f64, rate: f64) -> Vec<QuadBezier> {
    let mut turned = 0.0;
    chain_by_turns(
        problem,
        length,
        &|| reference_heading(problem),
        &mut |i, _, _| {
            let turn = if i == 0 && first != 0.0 {
                first
            } else {
                rate.signum() * rate.abs().min((std::f64::consts::PI - turned).max(0.0))
            };
            turned += turn * rate.signum();
            turn
        },
    )
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::Obstacle;

    /// Straight chains of 12 m segments from the origin along `heading`.
    fn straight(problem: &WindowProblem, heading: f64) -> Vec<f64> {
        let d = unit(heading) * 12.0;
        let curves: Vec<QuadBezier> = (0..problem.total_segments())
            .map(|i| {
                let p0 = d * i as f64;
                QuadBezier::new(p0, p0 + d * 0.5, p0 + d)
            })
            .collect();
        problem.decision_vector(&curves)
    }

    #[test]
    fn arriving_guesses_are_laid_out_for_the_distance_left() {
        // At 15 m/s, 31 m from the goal, the time objective's cruise (near
        // ℓ_max) would lay 44 m of guess toward a goal 31 m away; the
        // arriving window's guesses split the distance instead, so the
        // straight one already meets every limit (the paper's mean-speed
        // limits: slowing from 15 m/s within one segment breaks the
        // instantaneous floor, which the SCP, not the guess, restores).
        let config = PlannerConfig {
            objective: Objective::Time,
            limits: crate::Limits {
                instantaneous_speed_limits: false,
                ..crate::Limits::default()
            },
            ..PlannerConfig::default()
        };
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(7.5, 0.0)),
            Vec2::new(31.0, 0.0),
            3,
            true,
            &[],
        );
        let (_, z) = guesses(&problem, &config, None)
            .into_iter()
            .find(|(kind, _)| *kind == StartKind::GoalDirected)
            .expect("a goal-directed guess");
        let verdict = problem.verify(&problem.curves(&z));
        assert!(verdict.is_feasible(), "{:?}", verdict.violations);
    }

    #[test]
    fn a_rescue_tries_the_fan_guesses_nearest_to_feasible_first() {
        // A wall across the goal line: the guesses straight at it break the
        // clearance most, the wide ones least. The ranking keeps every guess
        // and orders them by how far each is from meeting the limits.
        let config = PlannerConfig::default();
        let wall: Vec<Obstacle> = (-4..=4)
            .map(|k| Obstacle::fixed(Vec2::new(20.0, 5.0 * k as f64), 3.0))
            .collect();
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(7.5, 0.0)),
            Vec2::new(100.0, 0.0),
            3,
            false,
            &wall,
        );
        let fixed = fan_guesses(&problem, &config);
        let ranked = ranked_fan_guesses(&problem, &config);
        assert_eq!(ranked.len(), fixed.len());
        for (kind, z) in &fixed {
            assert!(
                ranked.iter().any(|(k, y)| k == kind && y == z),
                "{kind:?} lost"
            );
        }
        let extents: Vec<f64> = ranked
            .iter()
            .map(|(_, z)| violation_extent(&problem, z))
            .collect();
        assert!(extents.windows(2).all(|w| w[0] <= w[1]), "{extents:?}");
        assert_ne!(
            ranked.iter().map(|g| g.0).collect::<Vec<_>>(),
            fixed.iter().map(|g| g.0).collect::<Vec<_>>(),
            "the wall reorders the fan"
        );
    }

    #[test]
    fn the_tightest_turn_meets_the_turn_radius_exactly() {
        for (half_leg, radius) in [(6.0, 5.0), (5.0, 5.0), (10.0, 3.0), (4.0, 20.0)] {
            let theta = tightest_turn(half_leg, radius);
            let p1 = Vec2::new(half_leg, 0.0);
            let c = QuadBezier::new(Vec2::zeros(), p1, p1 + unit(theta) * half_leg);
            assert!(
                (c.max_curvature() * radius - 1.0).abs() < 1e-6,
                "legs {half_leg}, radius {radius}: θ {theta}, κ·r {}",
                c.max_curvature() * radius
            );
        }
    }

    #[test]
    fn turn_back_guesses_reverse_the_heading_to_either_side() {
        let config = PlannerConfig::default();
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(7.5, 0.0)),
            Vec2::new(100.0, 0.0),
            3,
            false,
            &[],
        );
        let guesses = turn_back_guesses(&problem, &config);
        assert_eq!(guesses.len(), 8);
        let mut sides = (0, 0);
        for (kind, z) in &guesses {
            let StartKind::TurnBack(rate) = *kind else {
                panic!("{kind:?} is not a turn-back guess");
            };
            if rate > 0.0 {
                sides.0 += 1;
            } else {
                sides.1 += 1;
            }
            let curves = problem.curves(z);
            assert!(curves.windows(2).all(|w| (w[0].derivative(1.0).normalize()
                - w[1].derivative(0.0).normalize())
            .norm()
                < 1e-9));
            // Net turn in the guess's direction, segment by segment.
            let turns: Vec<f64> = curves
                .iter()
                .map(|c| {
                    wrap(angle_of(&c.derivative(1.0)) - angle_of(&c.derivative(0.0)))
                        * rate.signum()
                })
                .collect();
            let net: f64 = turns.iter().sum();
            assert!(
                net <= std::f64::consts::PI + 1e-9,
                "{kind:?} turns {turns:?}"
            );
            if turns[0] > 0.0 {
                // No veer first: three segments at ≥ 1.3 rad reverse the heading.
                assert!(
                    (net - std::f64::consts::PI).abs() < 1e-9,
                    "{kind:?} turns {turns:?}"
                );
            }
        }
        assert_eq!(sides, (4, 4));
    }

    fn order_with_obstacle_at(center: Vec2) -> Vec<StartKind> {
        let config = PlannerConfig::default();
        let obstacles = [Obstacle::fixed(center, 3.0)];
        let problem =
            WindowProblem::for_test(&config, None, Vec2::new(100.0, 0.0), 3, false, &obstacles);
        let mut starts = vec![
            (StartKind::Previous, straight(&problem, 0.0)),
            (StartKind::Guide, straight(&problem, 0.5)),
            (StartKind::GoalDirected, straight(&problem, 0.0)),
        ];
        warm_start_yields_to(StartKind::Guide, &problem, &mut starts);
        starts.into_iter().map(|(kind, _)| kind).collect()
    }

    #[test]
    fn a_warm_start_through_an_obstacle_gives_way_to_the_clear_guide_guess() {
        // On the warm start's line: it cuts 3 m into the circle, the guide
        // guess (0.5 rad above) clears it.
        assert_eq!(
            order_with_obstacle_at(Vec2::new(20.0, 0.0)),
            [
                StartKind::Guide,
                StartKind::Previous,
                StartKind::GoalDirected
            ]
        );
        // Clear of both: the warm start keeps its place.
        assert_eq!(
            order_with_obstacle_at(Vec2::new(20.0, -10.0)),
            [
                StartKind::Previous,
                StartKind::Guide,
                StartKind::GoalDirected
            ]
        );
        // On the guide guess's line instead: no reason to change.
        assert_eq!(
            order_with_obstacle_at(unit(0.5) * 20.0),
            [
                StartKind::Previous,
                StartKind::Guide,
                StartKind::GoalDirected
            ]
        );
    }
}
