//! The JSON documents of the public API: the window request, the scenario,
//! and the responses. The Python module and the HTTP service both speak
//! these, so the shapes and the defaults live here once.

use crate::backup::{closed_lap, lap_after, still_clear};
use crate::bezier::{QuadBezier, Vec2};
use crate::bounds;
use crate::check::{check_chain, Tolerance};
use crate::error::invalid;
use crate::guidance::GuideCache;
use crate::horizon::{
    plan_window_accounted, PlannerConfig, Segment, StartKind, StartPolicy, State, WindowFailure,
    WindowPlan, WindowRequest,
};
use crate::mission::{
    plan_full_knowledge, plan_mission, MissionResult, MissionStatus, WindowOutcome,
};
use crate::objectives::Objective;
use crate::obstacles::ObstacleField;
use crate::scenario::{
    DynamicObstacleDoc, NoFlyZoneDoc, Scenario, StaticObstacleDoc, TrajectoryObstacleDoc,
};
use crate::{Aircraft, Guidance, Limits, PlanError};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn arr(p: Vec2) -> [f64; 2] {
    [p.x, p.y]
}

/// Parses a JSON document, naming the path of the offending field.
pub fn parse<T: for<'de> Deserialize<'de>>(json: &str) -> Result<T, PlanError> {
    let de = &mut serde_json::Deserializer::from_str(json);
    serde_path_to_error::deserialize(de).map_err(|e| at_path(&e))
}

/// Parses a document already read into a value tree, naming the path of
/// the offending field.
pub fn parse_value<T: for<'de> Deserialize<'de>>(value: serde_json::Value) -> Result<T, PlanError> {
    serde_path_to_error::deserialize(value).map_err(|e| at_path(&e))
}

/// A deserialisation error as an invalid input naming the offending field
/// by its path (`limits.min_length`, `static_obstacles[3].radius`), or
/// `body` when the document itself is wrong.
pub fn at_path<E: std::fmt::Display>(e: &serde_path_to_error::Error<E>) -> PlanError {
    let path = e.path().to_string();
    let field = if path == "." || path.is_empty() {
        "body".to_string()
    } else {
        path
    };
    invalid(field, e.inner().to_string())
}

/// Where the UAV is when the window is planned: a request's `state`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDoc {
    /// Position [x, y], m; must lie outside every obstacle at `time`.
    pub position: [f64; 2],
    /// Velocity [vx, vy], m/s, non-zero (the aircraft cannot hover); omitted,
    /// the heading and speed are left free, as at a mission's start.
    #[serde(default)]
    pub velocity: Option<[f64; 2]>,
    /// Mission time, s: where the moving obstacles are, and when the plan's
    /// first segment starts. 0 when omitted.
    #[serde(default)]
    pub time: f64,
}

/// One segment of a path, as answers give it and `warm_start` takes it back.
/// As a warm-start entry only `control_points` and `start_time` are read
/// (its duration is `limits.segment_time`); the other fields may be omitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentDoc {
    /// [P0, P1, P2], each [x, y], m: the segment runs from P0 to P2.
    pub control_points: [[f64; 2]; 3],
    /// Mission time at P0, s.
    #[serde(default)]
    pub start_time: f64,
    /// Mission time at P2, s.
    #[serde(default)]
    pub end_time: f64,
    /// Exact arc length, m.
    #[serde(default)]
    pub length: f64,
    /// Mean speed, length over duration, m/s.
    #[serde(default)]
    pub speed: f64,
    /// Least instantaneous speed |B'(t)|/Δt along it, m/s.
    #[serde(default)]
    pub min_speed: f64,
    /// Greatest instantaneous speed along it, m/s (at one of its ends).
    #[serde(default)]
    pub max_speed: f64,
}

impl SegmentDoc {
    /// The segment as flown, over [start_time, end_time].
    pub fn to_segment(&self) -> Segment {
        Segment {
            curve: QuadBezier::new(
                v(self.control_points[0]),
                v(self.control_points[1]),
                v(self.control_points[2]),
            ),
            start_time: self.start_time,
            duration: self.end_time - self.start_time,
        }
    }

    /// The document of a planned segment, its length and mean speed filled in.
    pub fn from_segment(s: &Segment) -> Self {
        SegmentDoc {
            control_points: s.curve.p.map(arr),
            start_time: s.start_time,
            end_time: s.end_time(),
            length: s.length(),
            speed: s.speed(),
            min_speed: s.curve.derivative(s.curve.slowest_parameter()).norm() / s.duration,
            max_speed: s
                .curve
                .derivative(0.0)
                .norm()
                .max(s.curve.derivative(1.0).norm())
                / s.duration,
        }
    }
}

/// One window, as `POST /plan` and `uavplan.plan_window` take it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindowRequestDoc {
    /// Where the UAV is now.
    pub state: StateDoc,
    /// The mission's goal [x, y], m; must lie outside every static obstacle.
    pub goal: [f64; 2],
    /// Circles that never move. With `shortest_path` guidance the guide
    /// routes around every one sent, in view or not (the remembered map).
    pub static_obstacles: Vec<StaticObstacleDoc>,
    /// Circles moving at constant velocity, positioned at mission time 0.
    pub dynamic_obstacles: Vec<DynamicObstacleDoc>,
    /// Other aircraft's predicted flights, on the window's segment grid.
    pub trajectory_obstacles: Vec<TrajectoryObstacleDoc>,
    /// Convex polygons that never move.
    pub no_fly_zones: Vec<NoFlyZoneDoc>,
    /// What the window minimises.
    pub objective: Objective,
    /// Segment duration, length (hence speed) and turn-radius limits.
    pub limits: Limits,
    /// How many segments to plan (the paper's m; bounds: `bounds::SEGMENTS_PER_WINDOW`); only the first is to be flown.
    pub segments: usize,
    /// How far the aircraft sees, m: obstacles whose boundary stays farther
    /// than this from `state.position` throughout the window are ignored.
    /// `None` means `segments` × `limits.max_length`.
    pub field_of_view: Option<f64>,
    /// Drag and efficiency model; only the energy objective uses it.
    pub aircraft: Aircraft,
    /// Added to every obstacle radius, m (≥ 0).
    pub safety_margin: f64,
    /// How many starting guesses the window solves.
    pub start_policy: StartPolicy,
    /// How the window scores the way from its end to the goal.
    pub guidance: Guidance,
    /// Prefer plans that end with room to hold (a clear loiter circle at
    /// their end): a soft preference that costs planning time and objective.
    pub room_to_hold: bool,
    /// Unscored segments (bounds: `bounds::VIABILITY_TAIL`) the window must also find flyable past its
    /// `segments`, returned as `tail`; 0 is the paper's method.
    pub viability_tail: usize,
    /// Every plan must end in a verified backup (a way to hold inside the
    /// space seen); false is the paper's method.
    pub backup: bool,
    /// How long a backup must stay clear of the known moving obstacles, s
    /// (bounds: `bounds::HOLD_HORIZON`); at least one lap is checked.
    pub hold_horizon: f64,
    /// The most convex subproblems the window solves (bounds:
    /// `bounds::SOLVE_BUDGET`) when it has a `warm_start_backup` to fall
    /// back on; then it answers with the best plan found, or `continue`.
    pub solve_budget: usize,
    /// The previous answer's look-ahead segments: the guess the window
    /// starts from. Send `segments[1:backup_follows]` (no tail) when the
    /// answer had a backup, so that with `warm_start_backup` they form the
    /// commitment a `continue` answer flies on; else `segments[1:]`.
    pub warm_start: Option<Vec<SegmentDoc>>,
    /// The previous answer's `backup`. When the window finds no new plan
    /// and `warm_start` followed by this still verifies from `state`
    /// against what is in view now, the answer is `continue` with it.
    pub warm_start_backup: Option<Vec<SegmentDoc>>,
    /// The previous answer's `resume_rescue_after`: where a `continue`
    /// answer's rescue stopped when its solve budget ran out. This window
    /// tries its warm start and the guide's guess as always, then carries
    /// the rescue on from there instead of trying again the starting
    /// guesses that just failed from nearly the same state. 0 searches
    /// afresh.
    pub resume_rescue_after: usize,
    /// Wall-clock budget, ms; the best feasible plan found by then is returned.
    pub time_budget_ms: Option<f64>,
}

impl Default for WindowRequestDoc {
    fn default() -> Self {
        let c = PlannerConfig::default();
        WindowRequestDoc {
            state: StateDoc {
                position: [0.0, 0.0],
                velocity: None,
                time: 0.0,
            },
            goal: [100.0, 100.0],
            static_obstacles: Vec::new(),
            dynamic_obstacles: Vec::new(),
            trajectory_obstacles: Vec::new(),
            no_fly_zones: Vec::new(),
            objective: c.objective,
            limits: c.limits,
            segments: c.segments_per_window,
            field_of_view: c.field_of_view,
            aircraft: c.aircraft,
            safety_margin: c.safety_margin,
            start_policy: c.start_policy,
            guidance: c.guidance,
            room_to_hold: c.room_to_hold,
            viability_tail: c.viability_tail,
            backup: c.backup,
            hold_horizon: c.hold_horizon,
            solve_budget: c.solve_budget,
            warm_start: None,
            warm_start_backup: None,
            resume_rescue_after: 0,
            time_budget_ms: None,
        }
    }
}

/// One starting guess the window solved from, and how that solve ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StartDoc {
    /// Which guess it was.
    pub kind: StartKind,
    /// Segments this solve planned; an arriving solve may plan fewer than
    /// requested.
    pub segments: usize,
    /// Its result passed the exact check of every limit and obstacle.
    pub feasible: bool,
    /// Exact objective of its result, feasible or not, in the objective's
    /// units (m, s or J), cost-to-go included.
    pub objective: f64,
    /// SCP iterations this start took.
    pub scp_iterations: usize,
}

/// The work a window did to find its plan.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowStatsDoc {
    /// SCP iterations, summed over every start.
    pub scp_iterations: usize,
    /// Convex subproblems handed to Clarabel.
    pub solves: usize,
    /// SCP steps rejected, each shrinking the trust region: the subproblem
    /// failed, or the true merit fell well short of the model's prediction.
    pub rejected_steps: usize,
    /// Starts solved (the length of `starts`).
    pub starts_tried: usize,
    /// Starts whose result passed the exact check.
    pub starts_feasible: usize,
    /// The start whose result is the plan returned.
    pub winning_start: Option<StartKind>,
    /// Obstacles within the field of view, the only ones the plan was
    /// checked against.
    pub obstacles_in_view: usize,
    /// Wall-clock time of the whole window in the core, ms.
    pub solve_time_ms: f64,
    /// The part of `solve_time_ms` spent inside Clarabel, ms.
    pub solver_time_ms: f64,
    /// The window's `solve_budget` ran out before every start was tried.
    pub solve_budget_spent: bool,
}

/// How a window that returned a plan ended its search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowStatus {
    /// Every start the policy asks for was tried.
    Ok,
    /// The time budget cut the multi-start short; this is the best feasible
    /// plan found by then.
    Deadline,
    /// No new plan was found; the previous answer's plan and backup (the
    /// request's `warm_start` and `warm_start_backup`) still verify from
    /// `state` against what is in view now, and are returned to fly on.
    Continue,
}

/// The answer to one window that found a plan (`POST /plan`,
/// `uavplan.plan_window`). Every segment in it, tail included, passed the
/// exact check against the obstacles in view.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowResponseDoc {
    /// Whether every start the policy asks for was tried.
    pub status: WindowStatus,
    /// The planned segments, from `state`: `segments` of them, or possibly
    /// fewer when the plan arrives. Fly the first `commit`, then plan again.
    pub segments: Vec<SegmentDoc>,
    /// Flyable segments found beyond the plan (`viability_tail`), not scored;
    /// send them back after `segments[1:]` as the next warm start.
    pub tail: Vec<SegmentDoc>,
    /// The verified way to hold: it branches off after the first
    /// `backup_follows` segments of `segments`, and its last `backup_lap`
    /// segments are a closed holding pattern (flying them again repeats
    /// them). Empty when the plan reaches the goal or `backup` is off. If
    /// no later window finds a plan, fly `segments[:backup_follows]`, then
    /// this; send it back as `warm_start_backup`.
    pub backup: Vec<SegmentDoc>,
    /// Segments of `segments` the backup follows (≥ 1 when there is one).
    pub backup_follows: usize,
    /// Segments in the backup's closed lap.
    pub backup_lap: usize,
    /// On a `continue` answer whose solve budget ran out before any start
    /// gave a plan, where its rescue stopped: send it back as the next
    /// window's `resume_rescue_after`. 0 on every other answer.
    pub resume_rescue_after: usize,
    /// Segments to fly before planning again.
    pub commit: usize,
    /// The plan ends exactly at the goal.
    pub reached_goal: bool,
    /// The last segment is shorter than ℓ_min: the arrival fallback, used
    /// only when no full-length arrival exists and the goal is nearer than ℓ_min.
    pub short_last_segment: bool,
    /// The plan reaches the goal or ends with room to hold (a clear loiter
    /// circle at its end); false warns that it may lead into a pocket.
    pub room_to_hold: bool,
    /// Exact objective of `segments` plus the cost-to-go from their end, in
    /// the objective's units (m, s or J); the tail is not scored.
    pub objective_value: f64,
    /// Least exact clearance of the plan and its tail to the obstacles in
    /// view, grown by `safety_margin`, m; null when none was in view.
    pub min_clearance: f64,
    /// The work the window did.
    pub stats: WindowStatsDoc,
    /// Every start solved, in the order tried.
    pub starts: Vec<StartDoc>,
    /// The cost-to-go used: the requested `guidance`, or `paper` when the
    /// guide could not be built within the budget (then `warnings` says so).
    pub guidance: Guidance,
    /// Anything the planner did other than asked, each naming the option
    /// and the reason; empty when it did as asked.
    pub warnings: Vec<String>,
}

impl WindowResponseDoc {
    /// The answer for a window's plan; `commit` is always 1.
    pub fn from_plan(plan: &WindowPlan) -> Self {
        WindowResponseDoc {
            status: if plan.deadline_reached {
                WindowStatus::Deadline
            } else {
                WindowStatus::Ok
            },
            segments: plan.segments.iter().map(SegmentDoc::from_segment).collect(),
            tail: plan.tail.iter().map(SegmentDoc::from_segment).collect(),
            backup: docs(plan.backup.as_ref().map_or(&[][..], |b| &b.segments)),
            backup_follows: plan.backup.as_ref().map_or(0, |b| b.follows),
            backup_lap: plan.backup.as_ref().map_or(0, |b| b.lap_len),
            resume_rescue_after: 0,
            commit: 1,
            reached_goal: plan.reaches_goal,
            short_last_segment: plan.short_last,
            room_to_hold: plan.room_to_hold,
            objective_value: plan.objective_value,
            min_clearance: plan.min_clearance,
            stats: WindowStatsDoc {
                scp_iterations: plan.stats.iterations,
                solves: plan.stats.solves,
                rejected_steps: plan.stats.rejected_steps,
                starts_tried: plan.starts.len(),
                starts_feasible: plan.starts.iter().filter(|s| s.feasible).count(),
                winning_start: Some(plan.winning_start),
                obstacles_in_view: plan.obstacles_in_view,
                solve_time_ms: plan.wall_time_ms,
                solver_time_ms: plan.stats.solver_ms,
                solve_budget_spent: plan.solve_budget_spent,
            },
            starts: plan
                .starts
                .iter()
                .map(|s| StartDoc {
                    kind: s.kind,
                    segments: s.segments,
                    feasible: s.feasible,
                    objective: s.objective,
                    scp_iterations: s.stats.iterations,
                })
                .collect(),
            guidance: plan.guidance,
            warnings: plan.warnings.clone(),
        }
    }
}

fn docs(segments: &[Segment]) -> Vec<SegmentDoc> {
    segments.iter().map(SegmentDoc::from_segment).collect()
}

pub(crate) fn deadline(ms: Option<f64>) -> Result<Option<Instant>, PlanError> {
    match ms {
        None => Ok(None),
        Some(ms) if ms.is_finite() && ms > 0.0 => {
            Ok(Some(Instant::now() + Duration::from_secs_f64(ms / 1e3)))
        }
        Some(ms) => Err(invalid(
            "time_budget_ms",
            format!("must be a positive number, got {ms}"),
        )),
    }
}

/// The config a window request document names.
pub(crate) fn window_config(doc: &WindowRequestDoc) -> PlannerConfig {
    PlannerConfig {
        limits: doc.limits,
        aircraft: doc.aircraft,
        objective: doc.objective,
        segments_per_window: doc.segments,
        field_of_view: doc.field_of_view,
        safety_margin: doc.safety_margin,
        start_policy: doc.start_policy,
        guidance: doc.guidance,
        room_to_hold: doc.room_to_hold,
        viability_tail: doc.viability_tail,
        backup: doc.backup,
        hold_horizon: doc.hold_horizon,
        solve_budget: doc.solve_budget,
        ..PlannerConfig::default()
    }
}

/// A warm-start list as segments of `dt`, refusing non-finite points and
/// naming the entry.
fn warm_segments(
    field: &str,
    list: Option<&Vec<SegmentDoc>>,
    dt: f64,
) -> Result<Vec<Segment>, PlanError> {
    let mut out = Vec::new();
    for (i, s) in list.into_iter().flatten().enumerate() {
        if s.control_points.iter().flatten().any(|x| !x.is_finite()) || !s.start_time.is_finite() {
            return Err(invalid(
                format!("{field}[{i}].control_points"),
                "must be finite numbers",
            ));
        }
        let [p0, p1, p2] = s.control_points.map(v);
        out.push(Segment {
            curve: QuadBezier::new(p0, p1, p2),
            start_time: s.start_time,
            duration: dt,
        });
    }
    Ok(out)
}

/// Plans one window from its request document; when no new plan is found
/// but the previous plan and backup still verify, answers `continue`.
pub fn run_window(
    doc: &WindowRequestDoc,
    guides: &GuideCache,
) -> Result<WindowResponseDoc, PlanError> {
    let scenario = Scenario {
        static_obstacles: doc.static_obstacles.clone(),
        dynamic_obstacles: doc.dynamic_obstacles.clone(),
        trajectory_obstacles: doc.trajectory_obstacles.clone(),
        no_fly_zones: doc.no_fly_zones.clone(),
        limits: doc.limits,
        ..Scenario::default()
    };
    let field: ObstacleField = scenario.field();
    let config = window_config(doc);
    let dt = doc.limits.segment_time;
    let warm = warm_segments("warm_start", doc.warm_start.as_ref(), dt)?;
    let warm_backup = warm_segments("warm_start_backup", doc.warm_start_backup.as_ref(), dt)?;
    let resume_after = bounds::RESUME_RESCUE_AFTER.check_count(doc.resume_rescue_after)?;
    let req = WindowRequest {
        state: State {
            position: v(doc.state.position),
            velocity: doc.state.velocity.map(v),
            time: doc.state.time,
        },
        goal: v(doc.goal),
        field: &field,
        config: &config,
        guide: None,
        guide_cache: Some(guides),
        warm_start: doc.warm_start.as_ref().map(|_| &warm[..]),
        deadline: deadline(doc.time_budget_ms)?,
        leg: None,
        // The previous backup is what a window cut short falls back on.
        solves_left: (!warm_backup.is_empty()).then_some(config.solve_budget),
        resume_after,
    };
    let began = Instant::now();
    match plan_window_accounted(&req) {
        Ok(plan) => Ok(WindowResponseDoc::from_plan(&plan)),
        // Bad input is refused, never answered by flying on.
        Err(
            failure @ WindowFailure {
                error: PlanError::InvalidInput { .. },
                ..
            },
        ) => Err(failure.error),
        Err(failure) => {
            let committed = [&warm[..], &warm_backup[..]].concat();
            continue_answer(&req, &committed, &failure, began).ok_or(failure.error)
        }
    }
}

/// The `continue` answer: the previous plan and backup, flown on from the
/// request's state, when they still verify against what is in view; a lap
/// is added when the backup would run out of one. Its `solve_time_ms` is
/// the core's time since `began`: the failed search and this check.
fn continue_answer(
    req: &WindowRequest,
    committed: &[Segment],
    failure: &WindowFailure,
    began: Instant,
) -> Option<WindowResponseDoc> {
    let config = req.config;
    let lap = closed_lap(committed).unwrap_or(0);
    let mut chain = committed.to_vec();
    if lap > 0 && chain.len() < 1 + lap {
        let more = lap_after(&chain, lap);
        chain.extend(more);
    }
    let ends_at_goal = lap == 0 && chain.last().is_some_and(|s| s.curve.p[2] == req.goal);
    // Only a chain that ends at the goal or in a closed lap is a commitment.
    if !(ends_at_goal || lap > 0) || !still_clear(&chain, &req.state, req.field, config, false) {
        return None;
    }
    let plan_len = req.warm_start.map_or(0, |w| w.len()).clamp(1, chain.len());
    let (plan, backup) = chain.split_at(plan_len);
    let curves: Vec<QuadBezier> = plan.iter().map(|s| s.curve).collect();
    let end = curves.last()?.p[2];
    let view = req.field.in_view(
        req.state.position,
        req.state.time,
        chain.last()?.end_time() - req.state.time,
        config.field_of_view(),
        config.safety_margin,
    );
    let all: Vec<QuadBezier> = chain.iter().map(|s| s.curve).collect();
    let min_clearance = check_chain(
        &all,
        req.state.time,
        &config.limits,
        &view.obstacles,
        false,
        &Tolerance::default(),
    )
    .min_clearance;
    Some(WindowResponseDoc {
        status: WindowStatus::Continue,
        segments: docs(plan),
        tail: Vec::new(),
        backup: docs(backup),
        backup_follows: if backup.is_empty() { 0 } else { plan.len() },
        backup_lap: lap,
        resume_rescue_after: failure.resume_after.unwrap_or(0),
        commit: 1,
        reached_goal: ends_at_goal && backup.is_empty(),
        short_last_segment: false,
        room_to_hold: true,
        objective_value: config
            .cost()
            .evaluate_with_to_go(&curves, (req.goal - end).norm()),
        min_clearance,
        stats: WindowStatsDoc {
            scp_iterations: failure.stats.iterations,
            solves: failure.stats.solves,
            rejected_steps: failure.stats.rejected_steps,
            starts_tried: failure.starts_tried,
            starts_feasible: 0,
            winning_start: None,
            obstacles_in_view: failure.obstacles_in_view,
            solve_time_ms: began.elapsed().as_secs_f64() * 1e3,
            solver_time_ms: failure.stats.solver_ms,
            solve_budget_spent: failure.resume_after.is_some(),
        },
        starts: Vec::new(),
        guidance: config.guidance,
        warnings: vec![format!(
            "no new plan ({}); the previous plan and backup still verify and are returned to fly on",
            failure.error
        )],
    })
}

/// One window of a mission, as its answer's `windows` lists them; a
/// full-knowledge mission has one entry for the whole optimisation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MissionWindowDoc {
    /// Window number, from 0, in flight order.
    pub index: usize,
    /// Mission time at which the window was planned, s.
    pub time: f64,
    /// Whether it planned, flew on along the previous plan, or failed.
    pub outcome: WindowOutcome,
    /// SCP iterations, summed over every attempt, failed ones included.
    pub scp_iterations: usize,
    /// Convex subproblems handed to Clarabel, over every attempt.
    pub solves: usize,
    /// Starts solved, over every attempt.
    pub starts_tried: usize,
    /// Starts that passed the exact check in the attempt that planned; 0
    /// when the window found no fresh plan.
    pub starts_feasible: usize,
    /// The start whose result was kept; `None` when the window found no
    /// fresh plan.
    pub winning_start: Option<StartKind>,
    /// The plan flown reaches the goal or ends with room to hold.
    pub room_to_hold: Option<bool>,
    /// Obstacles within the field of view, the only ones the window's plan
    /// was checked against.
    pub obstacles_in_view: usize,
    /// Wall-clock time of the window, ms.
    pub wall_time_ms: f64,
    /// Why the window found no fresh plan (the planner's error); `None`
    /// when it planned.
    pub reason: Option<String>,
}

/// Exact measures of the path flown, against every obstacle of the mission,
/// not only those a window saw.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MetricsDoc {
    /// Total arc length, m.
    pub length: f64,
    /// Flight time, s: segments × `limits.segment_time`.
    pub time: f64,
    /// Energy by the aircraft model at each segment's local speed, J.
    pub energy: f64,
    /// Least exact clearance to the obstacles' own radii (no safety margin),
    /// m; negative would mean contact; null when there are no obstacles.
    pub min_clearance: f64,
    /// Least instantaneous speed anywhere on the path, m/s; null with no path.
    pub min_speed: f64,
    /// Greatest instantaneous speed anywhere on the path, m/s.
    pub max_speed: f64,
    /// Segments flown.
    pub segments: usize,
}

impl MetricsDoc {
    /// The document of a flown path's measures.
    pub fn from_metrics(m: &crate::mission::MissionMetrics) -> Self {
        MetricsDoc {
            length: m.length,
            time: m.time,
            energy: m.energy,
            min_clearance: m.min_clearance,
            min_speed: m.min_speed,
            max_speed: m.max_speed,
            segments: m.segments,
        }
    }
}

/// How a mission was planned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionMode {
    /// Window by window, each seeing only its field of view (the paper's method).
    RecedingHorizon,
    /// The whole path at once with every obstacle known (the paper's sec. III.D).
    FullKnowledge,
}

/// The answer to a whole mission (`POST /missions`, `uavplan.plan_mission`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MissionResponseDoc {
    /// How the mission ended.
    pub status: MissionStatus,
    /// `status` is `reached_goal`.
    pub reached_goal: bool,
    /// Why the mission did not arrive; `None` when it did.
    pub reason: Option<String>,
    /// How it was planned.
    pub mode: MissionMode,
    /// The objective it was planned for, the scenario's.
    pub objective: Objective,
    /// Corridors the stuck detector gave up before arriving (or stopping).
    pub reroutes: usize,
    /// The path flown from the start, one segment per window that flew one
    /// (with full knowledge, the optimised path).
    pub segments: Vec<SegmentDoc>,
    /// What the aircraft is left committed to after `segments`: the rest of
    /// its last plan and its backup, ending in `backup_lap` segments of a
    /// closed holding pattern that repeats; empty when it arrived.
    pub backup: Vec<SegmentDoc>,
    /// Segments in the closed lap that ends `backup`.
    pub backup_lap: usize,
    /// Every window, in flight order.
    pub windows: Vec<MissionWindowDoc>,
    /// Exact measures of `segments`.
    pub metrics: MetricsDoc,
    /// Wall-clock time of planning the whole mission, ms.
    pub wall_time_ms: f64,
    /// Each waypoint passed, in order: its `index`, the mission `time` of
    /// the closest approach, and that `distance`, m.
    pub waypoints_passed: Vec<crate::waypoint::WaypointPass>,
}

impl MissionResponseDoc {
    fn from_result(r: &MissionResult, mode: MissionMode, objective: Objective) -> Self {
        MissionResponseDoc {
            status: r.status,
            reached_goal: r.reached_goal(),
            reason: r.reason.clone(),
            mode,
            objective,
            reroutes: r.reroutes,
            segments: docs(&r.segments),
            backup: docs(&r.backup),
            backup_lap: closed_lap(&r.backup).unwrap_or(0),
            windows: r
                .windows
                .iter()
                .map(|w| MissionWindowDoc {
                    index: w.index,
                    time: w.time,
                    outcome: w.outcome,
                    scp_iterations: w.stats.iterations,
                    solves: w.stats.solves,
                    starts_tried: w.starts_tried,
                    starts_feasible: w.starts_feasible,
                    winning_start: w.winning_start,
                    room_to_hold: w.room_to_hold,
                    obstacles_in_view: w.obstacles_in_view,
                    wall_time_ms: w.wall_time_ms,
                    reason: w.reason.clone(),
                })
                .collect(),
            metrics: MetricsDoc::from_metrics(&r.metrics),
            wall_time_ms: r.wall_time_ms,
            waypoints_passed: r.waypoints_passed.clone(),
        }
    }
}

/// Runs a whole mission, receding-horizon or with full knowledge.
pub fn run_mission(
    scenario: &Scenario,
    mode: MissionMode,
    time_budget_ms: Option<f64>,
) -> Result<MissionResponseDoc, PlanError> {
    let mission = scenario.mission();
    let dl = deadline(time_budget_ms)?;
    let result = match mode {
        MissionMode::FullKnowledge => plan_full_knowledge(&mission, dl)?,
        MissionMode::RecedingHorizon => plan_mission(&mission, dl)?,
    };
    Ok(MissionResponseDoc::from_result(
        &result,
        mode,
        scenario.objective,
    ))
}

/// The defaults every layer shows and falls back to.
#[derive(Debug, Clone, Serialize)]
pub struct DefaultsDoc {
    /// What `limits` (and each field of it) is when a document omits it.
    pub limits: Limits,
    /// What `aircraft` is when omitted: the authors' public constants.
    pub aircraft: Aircraft,
    /// m when omitted: a scenario's `segments_per_window`, a request's
    /// `segments`.
    pub segments_per_window: usize,
    /// The largest `segments_per_window` (a request's `segments`) accepted.
    pub max_segments_per_window: usize,
    /// What `objective` is when omitted.
    pub objective: Objective,
    /// What `safety_margin` is when omitted, m.
    pub safety_margin: f64,
    /// What `start_policy` is when omitted.
    pub start_policy: StartPolicy,
    /// What `guidance` is when omitted.
    pub guidance: Guidance,
    /// What `room_to_hold` is when omitted.
    pub room_to_hold: bool,
    /// What `viability_tail` is when omitted, segments.
    pub viability_tail: usize,
    /// The longest `viability_tail` accepted, segments.
    pub max_viability_tail: usize,
    /// What `backup` is when omitted.
    pub backup: bool,
    /// What `hold_horizon` is when omitted, s.
    pub hold_horizon: f64,
    /// What `solve_budget` is when omitted.
    pub solve_budget: usize,
    /// V_opt, the airspeed minimising D/η for the default aircraft, m/s.
    pub optimal_speed: f64,
    /// (D/η)_opt at `optimal_speed`, J/m: what the energy objective charges
    /// per metre of cost-to-go.
    pub optimal_energy_per_metre: f64,
    /// What a fleet's `separation` is when omitted, m.
    pub separation: f64,
    /// A waypoint's acceptance radius when it names none, m.
    pub waypoint_radius: f64,
    /// The most aircraft a fleet document may hold.
    pub max_fleet: usize,
    /// The bound of every numeric setting, as validation applies it.
    pub bounds: Vec<crate::bounds::Bound>,
    /// The window request with every field at its default: the field list
    /// and defaults that outer layers mirror.
    pub window_request: WindowRequestDoc,
    /// The scenario document likewise (its `start`, `goal` and obstacles
    /// are placeholders a caller always sets).
    pub scenario: Scenario,
}

/// The defaults and bounds, as `uavplan.defaults()` returns them.
pub fn defaults() -> DefaultsDoc {
    let c = PlannerConfig::default();
    let (speed, e) = c.aircraft.optimal_cruise();
    DefaultsDoc {
        limits: c.limits,
        aircraft: c.aircraft,
        segments_per_window: c.segments_per_window,
        max_segments_per_window: crate::horizon::MAX_SEGMENTS_PER_WINDOW,
        objective: c.objective,
        safety_margin: c.safety_margin,
        start_policy: c.start_policy,
        guidance: c.guidance,
        room_to_hold: c.room_to_hold,
        viability_tail: c.viability_tail,
        max_viability_tail: crate::horizon::MAX_VIABILITY_TAIL,
        backup: c.backup,
        hold_horizon: c.hold_horizon,
        solve_budget: c.solve_budget,
        optimal_speed: speed,
        optimal_energy_per_metre: e,
        separation: crate::fleet::DEFAULT_SEPARATION,
        waypoint_radius: crate::waypoint::DEFAULT_ACCEPTANCE_RADIUS,
        max_fleet: crate::fleet::doc::MAX_FLEET,
        bounds: crate::bounds::ALL.to_vec(),
        window_request: WindowRequestDoc::default(),
        scenario: Scenario::default(),
    }
}
