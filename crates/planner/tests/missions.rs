//! Scenario and property tests: every plan the planner returns passes an
//! independent dense verifier, on the paper's random fields, its moving
//! obstacle scenarios and random fields drawn by proptest.

mod common;

use planner::horizon::StartPolicy;
use planner::horizon::{plan_window, PlannerConfig, Segment, State, WindowPlan, WindowRequest};
use planner::mission::{plan_mission, plan_mission_with_failures, MissionResult, MissionStatus};
use planner::scenario::Scenario;
use planner::{Guidance, GuideMap, Objective, Obstacle, ObstacleField, PlanError, Vec2};
use proptest::prelude::*;

fn all_obstacles(s: &Scenario) -> Vec<Obstacle> {
    s.field().obstacles
}

/// A window from `position` at `velocity` (time 0) toward the paper's goal,
/// with no guide, warm start or deadline.
fn window_to_the_goal<'a>(
    field: &'a ObstacleField,
    config: &'a PlannerConfig,
    position: Vec2,
    velocity: Vec2,
) -> WindowRequest<'a> {
    WindowRequest {
        state: State {
            position,
            velocity: Some(velocity),
            time: 0.0,
        },
        goal: Vec2::new(100.0, 100.0),
        field,
        config,
        guide: None,
        guide_cache: None,
        warm_start: None,
        deadline: None,
        leg: None,
        solves_left: None,
        resume_after: 0,
    }
}

/// What a window commits the aircraft to: the segments its backup follows
/// and the backup, or the whole plan when it arrives.
fn committed(plan: &WindowPlan) -> Vec<Segment> {
    match &plan.backup {
        Some(b) => [&plan.segments[..b.follows], &b.segments[..]].concat(),
        None => plan.segments.clone(),
    }
}

/// The last `lap` segments of `chain` end where they began, at the velocity
/// they began with.
fn closes(chain: &[Segment], lap: usize) -> bool {
    let (first, last) = (&chain[chain.len() - lap], &chain[chain.len() - 1]);
    (last.curve.p[2] - first.curve.p[0]).norm() < 1e-9
        && (last.curve.derivative(1.0) - first.curve.derivative(0.0)).norm() < 1e-9
}

/// The flown path and, unless the mission arrived, the backup it was left
/// on: both pass the dense verifier against every obstacle of the mission.
fn assert_flown_and_left_safe(result: &MissionResult, s: &Scenario) {
    let chain = [&result.segments[..], &result.backup[..]].concat();
    let short_last = result.reached_goal()
        && result
            .segments
            .last()
            .is_some_and(|seg| seg.length() < s.limits.min_length);
    let report = common::verify(&chain, &all_obstacles(s), &s.limits, short_last);
    assert!(
        report.violations.is_empty(),
        "{:?}: {:?}",
        s.name,
        report.violations
    );
    assert!(
        result.reached_goal() || !result.backup.is_empty(),
        "{:?} ended {:?} with nothing safe left to fly",
        s.name,
        result.status
    );
}

fn assert_mission_safe(s: &Scenario) -> MissionStatus {
    let result = plan_mission(&s.mission(), None).expect("a valid scenario");
    assert_flown_and_left_safe(&result, s);
    let short_last = result
        .segments
        .last()
        .is_some_and(|seg| seg.length() < s.limits.min_length);
    let report = common::verify(&result.segments, &all_obstacles(s), &s.limits, short_last);
    assert!(
        report.violations.is_empty(),
        "{:?}: {:?}",
        s.name,
        report.violations
    );
    if result.reached_goal() {
        let end = result.segments.last().expect("segments").curve.p[2];
        assert!(
            (end - Vec2::new(s.goal[0], s.goal[1])).norm() < 1e-9,
            "ends exactly at the goal"
        );
    }
    assert_leaves_the_start(&result.segments, s);
    result.status
}

/// Continuity with the start: the first segment starts at the mission's
/// start and, when a start velocity was given, leaves it at that velocity,
/// P1 − P0 = v·Δt/2.
fn assert_leaves_the_start(segments: &[Segment], s: &Scenario) {
    let first = segments.first().expect("at least one segment");
    let start = Vec2::new(s.start[0], s.start[1]);
    assert!(
        (first.curve.p[0] - start).norm() < 1e-12,
        "{:?}: the first segment starts at {:?}, not at the start {start:?}",
        s.name,
        first.curve.p[0]
    );
    if let Some([vx, vy]) = s.start_velocity {
        let given = Vec2::new(vx, vy);
        let half_dt = 0.5 * s.limits.segment_time;
        let tangent = first.curve.p[1] - first.curve.p[0];
        assert!(
            (tangent - given * half_dt).norm() < 1e-9 * (1.0 + given.norm()),
            "{:?}: the first segment leaves at {:?} m/s, not the given start velocity {given:?}",
            s.name,
            tangent / half_dt
        );
    }
}

/// `s` flown from a given start velocity.
fn with_start_velocity(mut s: Scenario, velocity: [f64; 2]) -> Scenario {
    s.start_velocity = Some(velocity);
    s
}

#[test]
fn missions_leave_the_start_at_the_given_velocity() {
    // Toward the goal, across the goal line and away from it: every mission
    // is safe and its first segment leaves at the given velocity.
    for velocity in [[9.0, 9.0], [12.0, 0.0], [0.0, -11.0]] {
        for seed in [1, 2] {
            assert_mission_safe(&with_start_velocity(Scenario::paper_random(seed), velocity));
        }
        assert_mission_safe(&with_start_velocity(Scenario::figure_9(true), velocity));
    }
}

#[test]
fn the_start_check_fails_a_first_segment_at_another_velocity() {
    let s = with_start_velocity(Scenario::paper_random(1), [9.0, 9.0]);
    let result = plan_mission(&s.mission(), None).expect("a valid scenario");
    assert_leaves_the_start(&result.segments, &s);
    // 1 cm off the given tangent: the start position still holds, the start
    // velocity (0.02 m/s off) does not.
    let mut bent = result.segments.clone();
    bent[0].curve.p[1].y += 0.01;
    let caught = std::panic::catch_unwind(|| assert_leaves_the_start(&bent, &s));
    let payload = caught.expect_err("a wrong start velocity fails the check");
    let message = payload.downcast_ref::<String>().map_or("", String::as_str);
    assert!(
        message.contains("not the given start velocity"),
        "{message}"
    );
}

#[test]
fn moving_obstacle_scenarios_arrive_safely_under_every_objective() {
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        for mut s in [
            Scenario::figure_9(false),
            Scenario::figure_9(true),
            Scenario::figure_10(false),
            Scenario::figure_10(true),
        ] {
            s.objective = objective;
            let status = assert_mission_safe(&s);
            assert_eq!(
                status,
                MissionStatus::ReachedGoal,
                "{:?} {objective:?}",
                s.name
            );
        }
    }
}

#[test]
fn paper_random_fields_are_never_violated() {
    // Safety is absolute: every committed segment of every mission passes.
    // The arrival rate is a quality figure measured by the benchmarks.
    for seed in 1..=6 {
        for objective in [Objective::Length, Objective::Time, Objective::Energy] {
            let mut s = Scenario::paper_random(seed);
            s.objective = objective;
            assert_mission_safe(&s);
        }
    }
}

#[test]
fn guided_missions_escape_every_trap_safely() {
    // U-traps opening toward the start, walls with one gap near an end, and
    // a baffle the aircraft cannot thread: with shortest-path guidance every
    // one arrives, under every objective, and passes the dense verifier.
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        for mut s in Scenario::trap_set() {
            s.guidance = Guidance::ShortestPath;
            s.start_policy = StartPolicy::FirstFeasible;
            s.objective = objective;
            let status = assert_mission_safe(&s);
            assert_eq!(
                status,
                MissionStatus::ReachedGoal,
                "{:?} {objective:?}",
                s.name
            );
        }
    }
}

#[test]
fn guided_windows_score_the_way_round_not_the_straight_line() {
    // Behind a wall the objective's cost-to-go is the guide's distance from
    // the window's end, which exceeds the straight line to the goal.
    let mut s = Scenario::wall_with_gap(8.0);
    s.guidance = Guidance::ShortestPath;
    let field = s.field();
    let config = s.config();
    let req = window_to_the_goal(&field, &config, Vec2::new(20.0, 20.0), Vec2::new(8.0, 8.0));
    let plan = plan_window(&req).expect("a plan in front of the wall");
    let end = plan.segments.last().expect("segments").curve.p[2];
    let planned: f64 = plan.segments.iter().map(|x| x.length()).sum();
    let guide = GuideMap::new(
        req.goal,
        field
            .obstacles
            .iter()
            .map(|o| planner::guidance::Circle {
                center: o.center,
                radius: o.radius,
            })
            .collect(),
    );
    let to_go = guide.cost_to_go(end).expect("reachable").distance_from(end);
    assert!((plan.objective_value - (planned + to_go)).abs() < 1e-6);
    assert!(
        to_go > (req.goal - end).norm() + 1.0,
        "the wall is in the way"
    );
}

#[test]
fn viability_tails_are_flyable_continuations_that_the_objective_ignores() {
    // With a tail, every window's plan goes on by `tail` more segments that
    // pass the dense verifier against the obstacles in view, joined C1 to the
    // plan; its objective is that of the planned segments alone; and
    // missions stay safe.
    for objective in [Objective::Length, Objective::Time, Objective::Energy] {
        let mut s = Scenario::paper_random(3);
        s.objective = objective;
        s.viability_tail = 1;
        // The straight-line cost-to-go, so the expected objective is plain.
        s.guidance = Guidance::Paper;
        let field = s.field();
        let config = s.config();
        let req = window_to_the_goal(&field, &config, Vec2::new(20.0, 15.0), Vec2::new(9.0, 8.0));
        let plan = plan_window(&req).expect("a plan");
        assert_eq!(plan.segments.len(), s.segments_per_window);
        assert_eq!(plan.tail.len(), 1);
        // The window's counters add up its starts' solver time and iterations.
        assert!(plan.stats.solver_ms > 0.0 && plan.stats.solver_ms <= plan.wall_time_ms);
        assert!(plan.stats.ipm_iterations >= plan.stats.solves && plan.stats.solves >= 1);
        // The tail reaches past the field of view, so it can only be clear
        // of what the window saw.
        let view = field.in_view(
            req.state.position,
            0.0,
            4.0 * s.limits.segment_time,
            config.field_of_view(),
            0.0,
        );
        let chain: Vec<_> = plan.segments.iter().chain(&plan.tail).copied().collect();
        let report = common::verify(&chain, &view.obstacles, &s.limits, false);
        assert!(report.violations.is_empty(), "{:?}", report.violations);
        let planned: Vec<_> = plan.segments.iter().map(|x| x.curve).collect();
        let scored = config.cost().evaluate(&planned, req.goal);
        assert!(
            (plan.objective_value - scored).abs() < 1e-6 * scored.abs().max(1.0),
            "{objective:?}: {} vs {scored}",
            plan.objective_value
        );
        assert_mission_safe(&s);
    }
}

#[test]
fn a_map_too_large_to_route_within_the_budget_falls_back_to_the_straight_line_and_says_so() {
    // 5,000 static circles (the service's cap) far from the flight: building
    // their tangent graph takes seconds (9 s on the benchmark machine), far
    // beyond a 1 s budget. The window must still answer within its budget,
    // with the straight line as cost-to-go and a warning that names the
    // reason. (At 300 ms a loaded machine could spend the whole budget on
    // the guide's set-up, which checks no deadline, and fail the window.)
    let far: Vec<Obstacle> = (0..5000)
        .map(|i| {
            let (a, b) = (
                (i as f64 * 0.618_034).fract(),
                (i as f64 * 0.754_878).fract(),
            );
            Obstacle::fixed(Vec2::new(300.0 + 900.0 * a, 300.0 + 900.0 * b), 3.0)
        })
        .collect();
    let field = ObstacleField::new(&far, &[]);
    let config = PlannerConfig::default();
    assert_eq!(config.guidance, Guidance::ShortestPath);
    let began = std::time::Instant::now();
    let req = WindowRequest {
        deadline: Some(began + std::time::Duration::from_secs(1)),
        ..window_to_the_goal(&field, &config, Vec2::new(0.0, 0.0), Vec2::new(9.0, 9.0))
    };
    let plan = plan_window(&req).expect("an open field has a plan");
    assert_eq!(plan.guidance, Guidance::Paper);
    assert!(
        plan.warnings.iter().any(|w| w.starts_with("guidance:")),
        "{:?}",
        plan.warnings
    );
    // The guide gave up at half the budget and left the window the rest:
    // no start was cut short by the budget, and the search is the whole
    // straight-line window's, start for start and iteration for iteration,
    // rather than a wall-clock bound on the answer.
    assert!(!plan.deadline_reached, "the guide left no time to plan");
    let paper_config = PlannerConfig {
        guidance: Guidance::Paper,
        ..config
    };
    let paper = plan_window(&WindowRequest {
        config: &paper_config,
        deadline: None,
        ..req
    })
    .expect("an open field has a plan");
    let kinds = |p: &planner::horizon::WindowPlan| -> Vec<_> {
        p.starts
            .iter()
            .map(|s| (s.kind, s.stats.iterations))
            .collect()
    };
    assert_eq!(kinds(&plan), kinds(&paper));
    assert_eq!(plan.segments, paper.segments);
    let report = common::verify(&plan.segments, &field.obstacles, &config.limits, false);
    assert!(report.violations.is_empty(), "{:?}", report.violations);
    // Without a budget the guide is built and used, and nothing is reported.
    let small = ObstacleField::new(&far[..50], &[]);
    let plan = plan_window(&WindowRequest {
        field: &small,
        deadline: None,
        ..req
    })
    .expect("a plan");
    assert_eq!(plan.guidance, Guidance::ShortestPath);
    assert!(plan.warnings.is_empty());
}

#[test]
fn bad_input_is_a_typed_error_naming_the_field() {
    let mut s = Scenario::paper_random(1);
    s.limits.min_length = 20.0;
    match plan_mission(&s.mission(), None) {
        Err(PlanError::InvalidInput { field, .. }) => assert_eq!(field, "limits.min_length"),
        other => panic!("expected invalid input, got {other:?}"),
    }
    let mut s = Scenario::paper_random(1);
    s.static_obstacles[3].radius = -1.0;
    match plan_mission(&s.mission(), None) {
        Err(PlanError::InvalidInput { field, .. }) => {
            assert_eq!(field, "static_obstacles[3].radius")
        }
        other => panic!("expected invalid input, got {other:?}"),
    }
    let mut s = Scenario::paper_random(1);
    s.static_obstacles[0].center = [0.5, 0.5];
    s.static_obstacles[0].radius = 2.0;
    match plan_mission(&s.mission(), None) {
        Err(PlanError::InvalidInput { field, reason }) => {
            assert_eq!(field, "start");
            assert!(reason.contains("static_obstacles[0]"), "{reason}");
        }
        other => panic!("expected invalid input, got {other:?}"),
    }
    let mut s = Scenario::paper_random(1);
    s.goal = [f64::NAN, 1.0];
    assert!(matches!(
        plan_mission(&s.mission(), None),
        Err(PlanError::InvalidInput { .. })
    ));
}

#[test]
fn a_walled_in_start_is_reported_infeasible_not_flown() {
    // A ring of circles around the start leaves no way out at ℓ ≥ 10 m.
    let ring: Vec<Obstacle> = (0..16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            Obstacle::fixed(Vec2::new(9.0 * a.cos(), 9.0 * a.sin()), 3.0)
        })
        .collect();
    let field = ObstacleField::new(&ring, &[]);
    let config = PlannerConfig::default();
    let req = WindowRequest {
        state: State {
            position: Vec2::zeros(),
            velocity: Some(Vec2::new(12.0, 0.0)),
            time: 0.0,
        },
        goal: Vec2::new(100.0, 100.0),
        field: &field,
        config: &config,
        guide: None,
        guide_cache: None,
        warm_start: None,
        deadline: None,
        leg: None,
        solves_left: None,
        resume_after: 0,
    };
    assert!(matches!(
        plan_window(&req),
        Err(PlanError::Infeasible { .. })
    ));
    // As a mission, the failed window is reported with the search it spent
    // (its solves used to read 0).
    let mission = planner::mission::Mission {
        start: Vec2::zeros(),
        goal: Vec2::new(100.0, 100.0),
        start_velocity: Some(Vec2::new(12.0, 0.0)),
        field,
        config,
        max_steps: None,
        waypoints: Vec::new(),
    };
    let result = plan_mission(&mission, None).expect("a valid mission");
    assert_eq!(result.status, MissionStatus::NoSafePlan);
    let window = &result.windows[0];
    assert!(result.segments.is_empty());
    assert!(window.stats.solves > 0 && window.stats.iterations > 0);
    assert!(window.starts_tried >= 3, "{} starts", window.starts_tried);
    assert_eq!(window.obstacles_in_view, ring.len());
}

/// Static circles (x, y, r) and moving ones (x, y, r, vx, vy).
type RandomField = (Vec<(f64, f64, f64)>, Vec<(f64, f64, f64, f64, f64)>);

fn field_strategy() -> impl Strategy<Value = RandomField> {
    (
        proptest::collection::vec((10.0..90.0f64, 10.0..90.0f64, 2.0..7.0f64), 0..25),
        proptest::collection::vec(
            (
                20.0..100.0f64,
                20.0..100.0f64,
                2.0..6.0f64,
                -5.0..5.0f64,
                -5.0..5.0f64,
            ),
            0..3,
        ),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Any window the planner returns on a random field, with static and
    /// moving circles, passes the dense verifier against what it saw.
    #[test]
    fn every_returned_window_passes_the_dense_verifier(
        (statics, dynamics) in field_strategy(),
        heading in -3.1..3.1f64, speed in 10.0..15.0f64,
        objective in prop_oneof![Just(Objective::Length), Just(Objective::Time), Just(Objective::Energy)],
    ) {
        let s: Vec<Obstacle> = statics.iter()
            .map(|&(x, y, r)| Obstacle::fixed(Vec2::new(x, y), r))
            .filter(|o| o.center.norm() > o.radius + 1.0)
            .collect();
        let d: Vec<Obstacle> = dynamics.iter()
            .map(|&(x, y, r, vx, vy)| Obstacle::moving(Vec2::new(x, y), r, Vec2::new(vx, vy)))
            .filter(|o| o.center.norm() > o.radius + 1.0)
            .collect();
        let field = ObstacleField::new(&s, &d);
        let config = PlannerConfig { objective, ..PlannerConfig::default() };
        let req = WindowRequest {
            state: State { position: Vec2::zeros(), velocity: Some(Vec2::new(heading.cos(), heading.sin()) * speed), time: 0.0 },
            goal: Vec2::new(100.0, 100.0),
            field: &field,
            config: &config,
            guide: None,
            guide_cache: None,
            warm_start: None,
            deadline: None,
            leg: None,
            solves_left: None,
            resume_after: 0,
        };
        match plan_window(&req) {
            Ok(plan) => {
                // The plan, and what it commits to: the segments its backup
                // follows and the backup, against every obstacle, seen or not.
                let all: Vec<Obstacle> = field.obstacles.clone();
                let report = common::verify(&plan.segments, &all, &config.limits, plan.short_last);
                prop_assert!(report.violations.is_empty(), "{:?}", report.violations);
                let chain = committed(&plan);
                let report = common::verify(&chain, &all, &config.limits, plan.short_last && plan.backup.is_none());
                prop_assert!(report.violations.is_empty(), "backup: {:?}", report.violations);
                match &plan.backup {
                    Some(b) => prop_assert!(b.follows >= 1 && closes(&chain, b.lap_len), "the backup ends in a closed lap"),
                    None => prop_assert!(plan.reaches_goal, "a receding plan carries a backup"),
                }
                let v0 = plan.segments[0].curve.derivative(0.0);
                prop_assert!((v0 - Vec2::new(heading.cos(), heading.sin()) * speed).norm() < 1e-9, "C1 with the state");
            }
            Err(PlanError::Infeasible { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {e:?}"),
        }
    }
}

#[test]
fn energy_missions_never_fly_past_the_efficiency_cut_off() {
    // The paper's η(V) reaches zero at 20 m/s, where the energy per metre
    // has no bound. Paper field 77 once arrived through a last segment
    // peaking at 21 m/s (5e5 J), and field 101 through one at 20.5 m/s
    // (2.4e5 J) when the cap waited for 75% of the cut-off; every energy
    // mission here stays below the cut-off at every point, sampled densely
    // and independently of the planner, and its energy stays within twice
    // the ideal cruise cost.
    for seed in [77, 166, 101, 1, 2] {
        let mut s = Scenario::paper_random(seed);
        s.objective = Objective::Energy;
        let result = plan_mission(&s.mission(), None).expect("a valid scenario");
        for (i, seg) in result.segments.iter().enumerate() {
            let peak = (0..=400)
                .map(|k| seg.curve.derivative(k as f64 / 400.0).norm() / seg.duration)
                .fold(0.0, f64::max);
            assert!(peak < 20.0, "seed {seed} segment {i}: {peak} m/s");
        }
        if result.reached_goal() {
            let ideal = result.metrics.length * s.aircraft.optimal_cruise().1;
            assert!(
                result.metrics.energy < 2.0 * ideal,
                "seed {seed}: {} J for {} m",
                result.metrics.energy,
                result.metrics.length
            );
        }
    }
}

#[test]
fn real_time_iteration_solves_less_and_stays_safe() {
    // A receding window may stop at its first settled, exactly feasible
    // iterate, since the next window carries the optimisation on. Over the
    // same fields that takes fewer subproblems than running every window to
    // convergence (summed: one field can fly a different way and cost more,
    // as field 4 does by 50 against 48), and every mission passes the dense
    // verifier.
    let mut totals = [0usize; 2];
    for seed in 1..=6 {
        let mut s = Scenario::paper_random(seed);
        s.objective = Objective::Length;
        let early = s.mission();
        let mut converged = s.mission();
        converged.config.scp.early_accept_after = 0;
        converged.config.scp.keep_feasible_warm_start = false;
        let mut solves = Vec::new();
        for mission in [early, converged] {
            let result = plan_mission(&mission, None).expect("a valid scenario");
            let short_last = result
                .segments
                .last()
                .is_some_and(|seg| seg.length() < s.limits.min_length);
            let report =
                common::verify(&result.segments, &all_obstacles(&s), &s.limits, short_last);
            assert!(report.violations.is_empty(), "{:?}", report.violations);
            assert!(result.reached_goal(), "seed {seed}: {:?}", result.status);
            solves.push(result.windows.iter().map(|w| w.stats.solves).sum::<usize>());
        }
        totals[0] += solves[0];
        totals[1] += solves[1];
    }
    assert!(totals[0] < totals[1], "{totals:?}");
}

/// The window after `plan`'s first segment, as a mission steps it: from
/// that segment's end, with the rest of the plan as the warm start.
fn next_window<'a>(first: &WindowRequest<'a>, plan: &'a WindowPlan, dt: f64) -> WindowRequest<'a> {
    let flown = plan.segments[0].curve;
    WindowRequest {
        state: State {
            position: flown.p[2],
            velocity: Some(flown.derivative(1.0) / dt),
            time: first.state.time + dt,
        },
        warm_start: Some(&plan.segments[1..]),
        ..*first
    }
}

#[test]
fn a_window_whose_warm_start_still_verifies_keeps_it_without_a_solve() {
    // Open fields: the previous plan, shifted and extended by a segment,
    // often still clears everything in view and has a backup. The window
    // then answers it unchanged, with no solve; with the setting off the
    // same window solves. Either answer passes the dense verifier.
    let mut kept = 0;
    for seed in 1..=12 {
        let s = Scenario::paper_random(seed);
        let field = s.field();
        let config = s.config();
        let dt = config.limits.segment_time;
        let first = window_to_the_goal(&field, &config, Vec2::zeros(), Vec2::new(8.0, 8.0));
        // A first window from the corner without a guide can find nothing
        // (then the field says nothing about keeping a warm start).
        let Ok(plan) = plan_window(&first) else {
            continue;
        };
        let req = next_window(&first, &plan, dt);
        let next = plan_window(&req).expect("a second plan");
        let verified = |plan: &WindowPlan| {
            let report = common::verify(&committed(plan), &all_obstacles(&s), &s.limits, false);
            assert!(report.violations.is_empty(), "{:?}", report.violations);
        };
        verified(&next);
        if next.stats.solves > 0 {
            continue;
        }
        kept += 1;
        assert_eq!(next.winning_start, planner::horizon::StartKind::Previous);
        assert!(next.backup.is_some(), "kept only with a verified backup");
        for (now, before) in next.segments.iter().zip(&plan.segments[1..]) {
            assert_eq!(now.curve, before.curve, "the warm start answered unchanged");
        }
        let off = PlannerConfig {
            scp: planner::scp::ScpSettings {
                keep_feasible_warm_start: false,
                ..config.scp
            },
            ..config
        };
        let solved = plan_window(&WindowRequest {
            config: &off,
            ..req
        })
        .expect("a plan");
        assert!(solved.stats.solves >= 1);
        verified(&solved);
    }
    assert!(
        kept >= 2,
        "only {kept} of 12 second windows kept their warm start"
    );
}

#[test]
fn a_mission_whose_windows_keep_failing_flies_on_its_backups_and_never_collides() {
    // Every second window is made to fail, and every fifth with the two
    // after it: three in a row. The aircraft flies on its commitment, holds
    // when that runs out, and takes a fresh plan when a window finds one.
    let fails = |i: usize| i > 0 && (i % 2 == 1 || i % 5 < 3);
    let mut held_or_flew_on = 0;
    for seed in [3, 8, 13] {
        for objective in [Objective::Length, Objective::Time] {
            let mut s = Scenario::paper_random(seed);
            s.objective = objective;
            let result = plan_mission_with_failures(&s.mission(), None, &fails).expect("valid");
            assert_flown_and_left_safe(&result, &s);
            assert_ne!(
                result.status,
                MissionStatus::NoSafePlan,
                "seed {seed}: {:?}",
                result.reason
            );
            held_or_flew_on += result
                .windows
                .iter()
                .filter(|w| w.outcome != planner::mission::WindowOutcome::Planned)
                .count();
            for (i, w) in result.windows.iter().enumerate() {
                if fails(i) {
                    assert_ne!(
                        w.outcome,
                        planner::mission::WindowOutcome::Planned,
                        "window {i}"
                    );
                }
            }
        }
    }
    assert!(held_or_flew_on > 0);
}

#[test]
fn a_goal_walled_in_by_a_ring_ends_holding_safely_with_the_reason() {
    let ring: Vec<[f64; 2]> = (0..28)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 28.0;
            [80.0 + 16.0 * a.cos(), 80.0 + 16.0 * a.sin()]
        })
        .collect();
    let mut s = Scenario {
        goal: [80.0, 80.0],
        ..Scenario::default()
    };
    s.static_obstacles = ring
        .iter()
        .map(|c| planner::scenario::StaticObstacleDoc {
            center: *c,
            radius: 2.5,
        })
        .collect();
    let result = plan_mission(&s.mission(), None).expect("valid");
    assert_eq!(result.status, MissionStatus::Holding, "{:?}", result.reason);
    assert!(result.reason.as_deref().is_some_and(|r| !r.is_empty()));
    assert_flown_and_left_safe(&result, &s);
    let lap = planner::backup::closed_lap(&result.backup).expect("it is left on a closed lap");
    assert!(closes(&result.backup, lap));
}

#[test]
fn what_a_window_commits_to_lies_inside_what_it_has_sensed_even_with_a_short_sensor() {
    // Sensors shorter than the window's reach (3 × 15 m): a plan may run
    // past what was seen, but the part of it the aircraft commits to, and
    // the backup after it, may not.
    let field = ObstacleField::new(&[], &[]);
    let mut planned = 0;
    for sensor in [12.0, 14.0, 16.0, 18.0, 20.0, 24.0, 30.0] {
        let config = PlannerConfig {
            field_of_view: Some(sensor),
            ..PlannerConfig::default()
        };
        let start = Vec2::new(0.0, 0.0);
        let req = window_to_the_goal(&field, &config, start, Vec2::new(8.0, 8.0));
        let Ok(plan) = plan_window(&req) else {
            continue; // no backed plan fits: the window fails, which is safe
        };
        planned += 1;
        for s in committed(&plan) {
            for k in 0..=50 {
                let p = s.curve.point(k as f64 / 50.0);
                assert!(
                    (p - start).norm() <= sensor + 1e-9,
                    "sensor {sensor} m: a committed point {:.2} m out",
                    (p - start).norm()
                );
            }
        }
    }
    assert!(planned >= 2, "open space leaves room for backed plans");
}

#[test]
fn a_window_with_a_plan_to_fly_on_stops_at_its_solve_budget_and_one_without_does_not() {
    // Every window after the first has a commitment to fly on, so its
    // budget binds; the first has none and is bounded by its deadline alone.
    // Many first windows settle within a budget of 2, so the test looks for
    // a field whose first window took more: were the first bound, none
    // would.
    let budgeted = |s: &Scenario| {
        let mut mission = s.mission();
        mission.config.solve_budget = 2;
        plan_mission(&mission, None).expect("valid")
    };
    let (s, result) = (1..=40)
        .map(Scenario::paper_random)
        .map(|s| {
            let r = budgeted(&s);
            (s, r)
        })
        .find(|(_, r)| r.windows[0].stats.solves > 2)
        .expect("a first window that took more than its budget of 2 solves");
    assert_flown_and_left_safe(&result, &s);
    assert_ne!(
        result.status,
        MissionStatus::NoSafePlan,
        "{:?}",
        result.reason
    );
    for w in &result.windows[1..] {
        assert!(
            w.stats.solves <= 2,
            "window {}: {} solves",
            w.index,
            w.stats.solves
        );
    }
}

#[test]
fn a_window_that_spends_its_solve_budget_says_so_and_the_mission_flies_on() {
    let s = Scenario::paper_random(8);
    let mut mission = s.mission();
    mission.config.solve_budget = 1;
    let result = plan_mission(&mission, None).expect("valid");
    assert_flown_and_left_safe(&result, &s);
    let cut_short: Vec<_> = result
        .windows
        .iter()
        .filter(|w| w.outcome != planner::mission::WindowOutcome::Planned)
        .collect();
    assert!(
        !cut_short.is_empty(),
        "one solve a window leaves some without a plan"
    );
    for w in cut_short {
        let reason = w.reason.as_deref().unwrap_or_default();
        assert!(
            reason.contains("solve budget of 1"),
            "window {}: {reason}",
            w.index
        );
    }
}

#[test]
fn without_backups_no_solve_budget_binds_since_a_commitment_may_end_nowhere() {
    // The paper's method: a window that ran out of solves would fly on
    // along a plan with nothing verified after it.
    let mut s = Scenario::paper_random(8);
    s.backup = false;
    let unbounded = plan_mission(&s.mission(), None).expect("valid");
    s.solve_budget = 1;
    let budgeted = plan_mission(&s.mission(), None).expect("valid");
    assert_eq!(budgeted.status, unbounded.status);
    assert_eq!(budgeted.segments, unbounded.segments);
    assert!(budgeted.windows[1..].iter().any(|w| w.stats.solves > 1));
}
