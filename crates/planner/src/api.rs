//! The JSON documents of the public API: the window request, the scenario,
//! and the responses. The Python module and the HTTP service both speak
//! these, so the shapes and the defaults live here once.

use crate::bezier::{QuadBezier, Vec2};
use crate::error::invalid;
use crate::horizon::{
    plan_window, PlannerConfig, Segment, StartKind, StartPolicy, State, WindowPlan, WindowRequest,
};
use crate::mission::{
    plan_full_knowledge, plan_mission, MissionResult, MissionStatus, WindowOutcome,
};
use crate::objectives::Objective;
use crate::obstacles::ObstacleField;
use crate::scenario::{DynamicObstacleDoc, Scenario, StaticObstacleDoc};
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
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." || path.is_empty() {
            "body".to_string()
        } else {
            path
        };
        invalid(field, e.inner().to_string())
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDoc {
    pub position: [f64; 2],
    #[serde(default)]
    pub velocity: Option<[f64; 2]>,
    #[serde(default)]
    pub time: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentDoc {
    pub control_points: [[f64; 2]; 3],
    #[serde(default)]
    pub start_time: f64,
    #[serde(default)]
    pub end_time: f64,
    #[serde(default)]
    pub length: f64,
    #[serde(default)]
    pub speed: f64,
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

    pub fn from_segment(s: &Segment) -> Self {
        SegmentDoc {
            control_points: s.curve.p.map(arr),
            start_time: s.start_time,
            end_time: s.end_time(),
            length: s.length(),
            speed: s.speed(),
        }
    }
}

/// One window, as `POST /plan` and `uavplan.plan_window` take it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindowRequestDoc {
    pub state: StateDoc,
    pub goal: [f64; 2],
    pub static_obstacles: Vec<StaticObstacleDoc>,
    pub dynamic_obstacles: Vec<DynamicObstacleDoc>,
    pub objective: Objective,
    pub limits: Limits,
    pub segments: usize,
    pub field_of_view: Option<f64>,
    pub aircraft: Aircraft,
    pub safety_margin: f64,
    pub start_policy: StartPolicy,
    pub guidance: Guidance,
    pub room_to_hold: bool,
    pub viability_tail: usize,
    /// The previous window's look-ahead segments (with its tail, if any).
    pub warm_start: Option<Vec<SegmentDoc>>,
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
            warm_start: None,
            time_budget_ms: None,
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StartDoc {
    pub kind: StartKind,
    pub segments: usize,
    pub feasible: bool,
    pub objective: f64,
    pub scp_iterations: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowStatsDoc {
    pub scp_iterations: usize,
    pub solves: usize,
    pub rejected_steps: usize,
    pub starts_tried: usize,
    pub starts_feasible: usize,
    pub winning_start: Option<StartKind>,
    pub obstacles_in_view: usize,
    pub solve_time_ms: f64,
    pub solver_time_ms: f64,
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
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WindowResponseDoc {
    pub status: WindowStatus,
    pub segments: Vec<SegmentDoc>,
    /// Flyable segments found beyond the plan (`viability_tail`), not scored;
    /// send them back after `segments[1:]` as the next warm start.
    pub tail: Vec<SegmentDoc>,
    /// Segments to fly before planning again.
    pub commit: usize,
    /// The plan ends exactly at the goal.
    pub reached_goal: bool,
    pub short_last_segment: bool,
    /// The plan reaches the goal or ends with room to hold (a clear loiter
    /// circle at its end); false warns that it may lead into a pocket.
    pub room_to_hold: bool,
    pub objective_value: f64,
    pub min_clearance: f64,
    pub stats: WindowStatsDoc,
    pub starts: Vec<StartDoc>,
    /// The cost-to-go used: the requested `guidance`, or `paper` when the
    /// guide could not be built within the budget (then `warnings` says so).
    pub guidance: Guidance,
    pub warnings: Vec<String>,
}

impl WindowResponseDoc {
    pub fn from_plan(plan: &WindowPlan) -> Self {
        WindowResponseDoc {
            status: if plan.deadline_reached {
                WindowStatus::Deadline
            } else {
                WindowStatus::Ok
            },
            segments: plan.segments.iter().map(SegmentDoc::from_segment).collect(),
            tail: plan.tail.iter().map(SegmentDoc::from_segment).collect(),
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

fn deadline(ms: Option<f64>) -> Result<Option<Instant>, PlanError> {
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

/// Plans one window from its request document.
pub fn run_window(doc: &WindowRequestDoc) -> Result<WindowResponseDoc, PlanError> {
    let scenario = Scenario {
        static_obstacles: doc.static_obstacles.clone(),
        dynamic_obstacles: doc.dynamic_obstacles.clone(),
        ..Scenario::default()
    };
    let field: ObstacleField = scenario.field();
    let config = PlannerConfig {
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
        ..PlannerConfig::default()
    };
    let warm: Option<Vec<Segment>> = doc.warm_start.as_ref().map(|w| {
        w.iter()
            .map(|s| Segment {
                curve: QuadBezier::new(
                    v(s.control_points[0]),
                    v(s.control_points[1]),
                    v(s.control_points[2]),
                ),
                start_time: s.start_time,
                duration: doc.limits.segment_time,
            })
            .collect()
    });
    if let Some(w) = &warm {
        for (i, s) in w.iter().enumerate() {
            if s.curve
                .p
                .iter()
                .any(|p| !p.x.is_finite() || !p.y.is_finite())
            {
                return Err(invalid(
                    format!("warm_start[{i}].control_points"),
                    "must be finite numbers",
                ));
            }
        }
    }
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
        warm_start: warm.as_deref(),
        deadline: deadline(doc.time_budget_ms)?,
    };
    plan_window(&req).map(|p| WindowResponseDoc::from_plan(&p))
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MissionWindowDoc {
    pub index: usize,
    pub time: f64,
    pub outcome: WindowOutcome,
    pub scp_iterations: usize,
    pub solves: usize,
    pub starts_tried: usize,
    pub starts_feasible: usize,
    pub winning_start: Option<StartKind>,
    /// The plan flown reaches the goal or ends with room to hold.
    pub room_to_hold: Option<bool>,
    pub obstacles_in_view: usize,
    pub wall_time_ms: f64,
    pub reason: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MetricsDoc {
    pub length: f64,
    pub time: f64,
    pub energy: f64,
    pub min_clearance: f64,
    pub segments: usize,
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

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MissionResponseDoc {
    pub status: MissionStatus,
    pub reached_goal: bool,
    pub reason: Option<String>,
    pub mode: MissionMode,
    pub objective: Objective,
    /// Corridors the stuck detector gave up before arriving (or stopping).
    pub reroutes: usize,
    pub segments: Vec<SegmentDoc>,
    pub windows: Vec<MissionWindowDoc>,
    pub metrics: MetricsDoc,
    pub wall_time_ms: f64,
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
            segments: r.segments.iter().map(SegmentDoc::from_segment).collect(),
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
            metrics: MetricsDoc {
                length: r.metrics.length,
                time: r.metrics.time,
                energy: r.metrics.energy,
                min_clearance: r.metrics.min_clearance,
                segments: r.metrics.segments,
            },
            wall_time_ms: r.wall_time_ms,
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
    pub limits: Limits,
    pub aircraft: Aircraft,
    pub segments_per_window: usize,
    pub max_segments_per_window: usize,
    pub objective: Objective,
    pub safety_margin: f64,
    pub start_policy: StartPolicy,
    pub guidance: Guidance,
    pub room_to_hold: bool,
    pub viability_tail: usize,
    pub max_viability_tail: usize,
    pub optimal_speed: f64,
    pub optimal_energy_per_metre: f64,
    /// The bound of every numeric setting, as validation applies it.
    pub bounds: Vec<crate::bounds::Bound>,
    /// The window request with every field at its default: the field list
    /// and defaults that outer layers mirror.
    pub window_request: WindowRequestDoc,
    /// The scenario document likewise (its `start`, `goal` and obstacles
    /// are placeholders a caller always sets).
    pub scenario: Scenario,
}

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
        optimal_speed: speed,
        optimal_energy_per_metre: e,
        bounds: crate::bounds::ALL.to_vec(),
        window_request: WindowRequestDoc::default(),
        scenario: Scenario::default(),
    }
}
