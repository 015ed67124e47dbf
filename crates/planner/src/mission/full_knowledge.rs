//! The full-knowledge optimisation of a whole mission at once (the paper's
//! sec. III.D comparison), started from the shortest path around every
//! obstacle and from the receding-horizon mission.

use super::{plan_mission, Mission, MissionResult, MissionStatus, WindowOutcome, WindowReport};
use crate::bezier::{QuadBezier, Vec2};
use crate::guidance::{Circle, GuideMap};
use crate::horizon::{timed_segments, StartKind};
use crate::objectives::Objective;
use crate::obstacles::ObstacleField;
use crate::scp::{ScpSettings, ScpStats, Solver, WindowProblem};
use crate::zone_cover::zone_cover;
use crate::PlanError;
use std::time::Instant;

/// Optimises the whole mission at once with every obstacle known (the
/// paper's sec. III.D comparison). It starts from two paths, each solved at
/// its own segment count n, one fewer, and two fewer for the time objective
/// or one more for the others: the shortest path around every static
/// obstacle, steered into a chain, and the receding-horizon mission when it
/// arrives. So it does not depend on the receding run succeeding. The best
/// exact objective among feasible results wins; the receding-horizon chain
/// itself when none is feasible and it arrived.
pub fn plan_full_knowledge(
    mission: &Mission,
    deadline: Option<Instant>,
) -> Result<MissionResult, PlanError> {
    let began = Instant::now();
    mission.validate()?;
    if !mission.waypoints.is_empty() {
        return Err(crate::error::invalid(
            "waypoints",
            "full knowledge does not take waypoint routes yet; plan them with the receding horizon",
        ));
    }
    let inflated = mission.inflated_field();
    let mut starts: Vec<Vec<QuadBezier>> = guide_path(mission, &inflated, deadline)
        .into_iter()
        .collect();
    let receding = plan_mission(mission, deadline)?;
    let rh_curves: Vec<QuadBezier> = receding.segments.iter().map(|s| s.curve).collect();
    if receding.reached_goal() {
        starts.push(rh_curves.clone());
    }
    let best = best_whole_chain(mission, &inflated, &starts, deadline);
    match best {
        Some((curves, stats)) => Ok(whole_mission(mission, &curves, stats, inflated.len(), began)),
        // The receding-horizon mission is itself a feasible full plan.
        None if receding.reached_goal() => Ok(whole_mission(
            mission,
            &rh_curves,
            ScpStats::default(),
            inflated.len(),
            began,
        )),
        None => Ok(MissionResult {
            reason: Some(format!(
                "no whole-mission chain from the shortest path converged, and the receding-horizon mission did not arrive: {}",
                receding.reason.clone().unwrap_or_default()
            )),
            wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
            ..receding
        }),
    }
}

/// The shortest path around every static obstacle (grown by 1 m, so that
/// the guess keeps off them), as straight segments of about ℓ_max·0.8
/// steered along it: a guess whose points the SCP makes C1. `None` when no
/// way round exists, it does not reach the goal within a generous count, or
/// its graph cannot be built by `deadline`.
fn guide_path(
    mission: &Mission,
    inflated: &ObstacleField,
    deadline: Option<Instant>,
) -> Option<Vec<QuadBezier>> {
    let circles: Vec<Circle> = inflated
        .obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| Circle {
            center: o.center,
            radius: o.radius + 1.0,
        })
        .chain(zone_cover(&inflated.zones, 1.0)?)
        .collect();
    let guide = GuideMap::build(mission.goal, circles, deadline)?;
    let limits = &mission.config.limits;
    let step = 0.5 * (limits.min_length + limits.max_length);
    let mut points = vec![mission.start];
    for _ in 0..mission.step_budget() {
        let x = *points.last()?;
        let left = (mission.goal - x).norm();
        if left <= step {
            points.push(mission.goal);
            return Some(
                points
                    .windows(2)
                    .map(|w| QuadBezier::new(w[0], 0.5 * (w[0] + w[1]), w[1]))
                    .collect(),
            );
        }
        let aim = guide.aim(x, step, 0.5)?;
        let toward = aim - x;
        points.push(x + toward * (step / toward.norm().max(1e-9)));
    }
    None
}

/// The segment counts tried from a start of n segments.
fn segment_counts(objective: Objective, n: usize) -> Vec<usize> {
    if objective == Objective::Time {
        vec![n, n.saturating_sub(1), n.saturating_sub(2)]
    } else {
        vec![n, n.saturating_sub(1), n + 1]
    }
}

/// The feasible chain of least exact objective over the starts and the
/// segment counts tried from each.
fn best_whole_chain(
    mission: &Mission,
    inflated: &ObstacleField,
    starts: &[Vec<QuadBezier>],
    deadline: Option<Instant>,
) -> Option<(Vec<QuadBezier>, ScpStats)> {
    let config = &mission.config;
    let settings = ScpSettings {
        max_iterations: 200,
        ..config.scp
    };
    let mut best: Option<(f64, Vec<QuadBezier>, ScpStats)> = None;
    for start in starts {
        let short_last = start
            .last()
            .is_some_and(|c| c.arc_length() < config.limits.min_length);
        let n = start.len();
        for count in segment_counts(config.objective, n)
            .into_iter()
            .filter(|&c| c >= 1)
        {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
            let problem = whole_problem(mission, inflated, count, short_last, settings);
            let z0 = if count == n {
                problem.decision_vector(start)
            } else {
                resampled_guess(&problem, start, count)
            };
            let outcome = Solver::new(&problem).run(z0, deadline);
            if outcome.verdict.is_feasible()
                && best.as_ref().is_none_or(|b| outcome.objective < b.0)
            {
                best = Some((outcome.objective, outcome.curves, outcome.stats));
            }
        }
    }
    best.map(|(_, curves, stats)| (curves, stats))
}

/// The whole mission as one terminal problem of `count` segments against
/// every obstacle.
fn whole_problem<'a>(
    mission: &Mission,
    inflated: &'a ObstacleField,
    count: usize,
    short_last: bool,
    settings: ScpSettings,
) -> WindowProblem<'a> {
    let config = &mission.config;
    let dt = config.limits.segment_time;
    WindowProblem {
        start: mission.start,
        start_tangent: mission.start_velocity.map(|v| v * (0.5 * dt)),
        start_time: 0.0,
        segments: count,
        tail: 0,
        goal: mission.goal,
        terminal: true,
        guide: None,
        loiter_radius: None,
        backup: None,
        via: None,
        short_last,
        obstacles: &inflated.obstacles,
        keepouts: &inflated.keepouts,
        zones: &inflated.zones,
        limits: config.limits,
        cost: config.cost(),
        settings,
    }
}

/// The decision vector of `count` segments laid along the receding-horizon
/// chain (its free first control point halfway to the first resampled point
/// when no start velocity is given).
fn resampled_guess(problem: &WindowProblem, rh_curves: &[QuadBezier], count: usize) -> Vec<f64> {
    let pts = resample(rh_curves, count);
    let mut z = Vec::new();
    if problem.start_tangent.is_none() {
        let p1 = rh_curves[0].p[0] + (pts[0] - rh_curves[0].p[0]) * 0.5;
        z.extend([p1.x, p1.y]);
    }
    for p in &pts[..count - 1] {
        z.extend([p.x, p.y]);
    }
    z
}

/// The whole-mission result of one planned chain: a single window that
/// saw every obstacle.
fn whole_mission(
    mission: &Mission,
    curves: &[QuadBezier],
    stats: ScpStats,
    obstacles: usize,
    began: Instant,
) -> MissionResult {
    let segments = timed_segments(curves, 0.0, mission.config.limits.segment_time);
    let wall = began.elapsed().as_secs_f64() * 1e3;
    MissionResult {
        status: MissionStatus::ReachedGoal,
        reason: None,
        backup: Vec::new(),
        reroutes: 0,
        waypoints_passed: Vec::new(),
        metrics: mission.metrics(&segments),
        windows: vec![WindowReport {
            index: 0,
            time: 0.0,
            outcome: WindowOutcome::Planned,
            stats,
            starts_tried: 1,
            starts_feasible: 1,
            winning_start: Some(StartKind::Previous),
            room_to_hold: None,
            obstacles_in_view: obstacles,
            wall_time_ms: wall,
            reason: None,
        }],
        segments,
        wall_time_ms: wall,
    }
}

/// The guess for a chain of `n` segments along an existing path: its
/// positions at n equal steps of its own parameter.
fn resample(curves: &[QuadBezier], n: usize) -> Vec<Vec2> {
    let total = curves.len() as f64;
    (1..=n)
        .map(|j| {
            let s = total * j as f64 / n as f64;
            let i = (s.floor() as usize).min(curves.len() - 1);
            curves[i].point(s - i as f64)
        })
        .collect()
}
