//! The receding-horizon mission (fly one segment, plan again) and the
//! full-knowledge optimisation of a whole mission at once. A mission runs
//! as a state machine (`run`) that remembers what it has seen (`memory`)
//! and watches its progress (`stuck`).

mod committed;
mod full_knowledge;
mod memory;
mod run;
mod stuck;

pub use committed::Committed;
pub use full_knowledge::plan_full_knowledge;
pub(crate) use memory::{corridor_blocker, distance_along};
pub use stuck::StuckSettings;
pub(crate) use stuck::{Route, StuckDetector};

use crate::bezier::{QuadBezier, Vec2};
use crate::check::{check_chain, check_keepouts, check_zones, Tolerance};
use crate::error::{invalid, require_finite_point};
use crate::horizon::{PlannerConfig, Segment, StartKind};
use crate::objectives::segment_energy;
use crate::obstacles::ObstacleField;
use crate::scp::ScpStats;
use crate::waypoint::Waypoint;
use crate::{Obstacle, PlanError};
use run::{Ending, MissionRun};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// A whole mission: where from, where to, what is in the way, how to fly.
#[derive(Debug, Clone)]
pub struct Mission {
    /// Where the mission starts [x, y], m, at mission time 0; must lie
    /// outside every obstacle.
    pub start: Vec2,
    /// Where it must end [x, y], m; must lie outside every static obstacle
    /// grown by the safety margin.
    pub goal: Vec2,
    /// `None` leaves the initial heading and speed to the planner.
    pub start_velocity: Option<Vec2>,
    /// Every obstacle of the mission: each window sees those in its field of
    /// view, a full-knowledge solve all of them.
    pub field: ObstacleField,
    /// How every window plans.
    pub config: PlannerConfig,
    /// Windows before the mission gives up; `None` picks a bound from the
    /// straight-line distance.
    pub max_steps: Option<usize>,
    /// Via points passed in order before the goal (see `waypoint`).
    pub waypoints: Vec<Waypoint>,
}

/// How a mission ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionStatus {
    /// The last committed segment ends exactly at the goal.
    ReachedGoal,
    /// The aircraft is left on its verified backup: no way to the goal is
    /// known (the distance to go stopped shrinking for many windows, for
    /// example at a goal enclosed by obstacles), or the window budget ran
    /// out while it held. `MissionResult::backup` is what it flies.
    Holding,
    /// A window found no plan and the commitment left no safe segment: only
    /// a moving obstacle seen after it was verified, or the first window,
    /// can bring this about.
    NoSafePlan,
    /// The window budget (`Mission::max_steps`, or the bound picked from the
    /// distance) ran out before the goal, while not holding.
    StepBudgetExhausted,
    /// The caller's time budget ran out.
    Deadline,
}

/// What one window of a mission did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowOutcome {
    /// A fresh plan was found and its first segment flown.
    Planned,
    /// No fresh plan; the commitment's next segment (the rest of an earlier
    /// plan, or its backup's transition), still clear of everything now in
    /// view, was flown instead.
    FlewPreviousPlan,
    /// No fresh plan; a segment of the backup's holding pattern was flown.
    Held,
    /// No fresh plan and no previous one left to fly: the mission ends here.
    Failed,
}

/// Per-window record of a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowReport {
    /// Window number, from 0, in flight order.
    pub index: usize,
    /// Mission time at which the window was planned, s.
    pub time: f64,
    /// Whether it planned, flew on along the previous plan, or failed.
    pub outcome: WindowOutcome,
    /// SCP counters summed over every attempt, failed ones included.
    pub stats: ScpStats,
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MissionMetrics {
    /// Total arc length, m.
    pub length: f64,
    /// Flight time, s: segments × `limits.segment_time`.
    pub time: f64,
    /// Energy by the aircraft model at each segment's local speed, J.
    pub energy: f64,
    /// Exact least clearance to every obstacle of the mission, m.
    pub min_clearance: f64,
    /// Least instantaneous speed |B'(t)|/Δt anywhere on the path, m/s
    /// (an arriving short last segment may dip below V_min).
    pub min_speed: f64,
    /// Greatest instantaneous speed anywhere on the path, m/s.
    pub max_speed: f64,
    /// Segments flown.
    pub segments: usize,
}

/// What a mission flew, and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionResult {
    /// How the mission ended.
    pub status: MissionStatus,
    /// Why the mission did not arrive; `None` when it did.
    pub reason: Option<String>,
    /// What the aircraft is committed to fly after the last flown segment:
    /// the rest of its plan and its backup, ending in laps of the holding
    /// pattern (which repeat); empty when it arrived or never planned.
    pub backup: Vec<Segment>,
    /// Corridors the stuck detector gave up (shortest-path guidance only).
    pub reroutes: usize,
    /// The path flown from the start, one segment per window that flew one
    /// (with full knowledge, the optimised path).
    pub segments: Vec<Segment>,
    /// Every window, in flight order; a full-knowledge mission has one
    /// entry for the whole optimisation.
    pub windows: Vec<WindowReport>,
    /// Exact measures of `segments`.
    pub metrics: MissionMetrics,
    /// Wall-clock time of planning the whole mission, ms.
    pub wall_time_ms: f64,
    /// Each waypoint passed, in order; all of them when the mission
    /// reached its goal.
    pub waypoints_passed: Vec<crate::waypoint::WaypointPass>,
}

impl MissionResult {
    /// The last segment flown ends at the goal (`MissionStatus::ReachedGoal`).
    pub fn reached_goal(&self) -> bool {
        self.status == MissionStatus::ReachedGoal
    }
}

impl Mission {
    /// The first input out of range, as `PlanError::InvalidInput`: the
    /// settings, a non-finite point, a zero start velocity, a start inside
    /// an obstacle or a goal inside a static one.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.config.validate()?;
        require_finite_point("start", &self.start)?;
        require_finite_point("goal", &self.goal)?;
        if let Some(v) = self.start_velocity {
            require_finite_point("start_velocity", &v)?;
            if v.norm() < 1e-9 {
                return Err(invalid(
                    "start_velocity",
                    "must be non-zero; omit it to leave the heading free",
                ));
            }
        }
        self.field.validate()?;
        if let Some(id) = self.field.covering(self.start, 0.0) {
            return Err(invalid("start", format!("lies inside {}", id.field())));
        }
        for (o, id) in self.field.obstacles.iter().zip(&self.field.ids) {
            if o.is_static()
                && (o.center - self.goal).norm() <= o.radius + self.config.safety_margin
            {
                return Err(invalid("goal", format!("lies inside {}", id.field())));
            }
        }
        for (k, w) in self.waypoints.iter().enumerate() {
            w.validate(k)?;
            if let Some(id) =
                self.field
                    .static_cover(w.position, w.radius, self.config.safety_margin)
            {
                return Err(invalid(
                    format!("waypoints[{k}]"),
                    format!("its acceptance disc lies inside {}", id.field()),
                ));
            }
        }
        Ok(())
    }

    /// The points the mission passes in order after its start: each
    /// waypoint, then the goal.
    pub fn route(&self) -> impl Iterator<Item = Vec2> + '_ {
        self.waypoints
            .iter()
            .map(|w| w.position)
            .chain(std::iter::once(self.goal))
    }

    /// Windows the mission may take before it gives up: `max_steps`, or by
    /// default four times the straight-line distance in shortest segments,
    /// and 40 more.
    pub fn step_budget(&self) -> usize {
        self.max_steps.unwrap_or_else(|| {
            let d = crate::waypoint::route_length(self.start, self.route());
            (4.0 * d / self.config.limits.min_length).ceil() as usize + 40
        })
    }

    /// Every obstacle of the mission, keep-out discs included, grown by the
    /// safety margin.
    fn inflated_field(&self) -> ObstacleField {
        let margin = self.config.safety_margin;
        ObstacleField {
            obstacles: self
                .field
                .obstacles
                .iter()
                .map(|o| Obstacle {
                    radius: o.radius + margin,
                    ..*o
                })
                .collect(),
            ids: self.field.ids.clone(),
            keepouts: self
                .field
                .keepouts
                .iter()
                .map(|k| k.inflated(margin))
                .collect(),
            keepout_ids: self.field.keepout_ids.clone(),
            zones: self
                .field
                .zones
                .iter()
                .map(|z| z.inflated(margin))
                .collect(),
            zone_ids: self.field.zone_ids.clone(),
        }
    }

    /// Exact metrics of a flown chain against every obstacle of the mission.
    pub fn metrics(&self, segments: &[Segment]) -> MissionMetrics {
        let curves: Vec<QuadBezier> = segments.iter().map(|s| s.curve).collect();
        let inflated = self.inflated_field();
        let tol = Tolerance::default();
        let mut verdict = check_chain(
            &curves,
            0.0,
            &self.config.limits,
            &inflated.obstacles,
            true,
            &tol,
        );
        let dt = self.config.limits.segment_time;
        check_keepouts(&curves, 0.0, dt, &inflated.keepouts, &tol, &mut verdict);
        check_zones(&curves, &inflated.zones, &tol, &mut verdict);
        MissionMetrics {
            length: curves.iter().map(|c| c.arc_length()).sum(),
            time: segments.len() as f64 * dt,
            energy: curves
                .iter()
                .map(|c| segment_energy(&self.config.aircraft, c, dt))
                .sum(),
            min_clearance: verdict.min_clearance + self.config.safety_margin,
            min_speed: curves
                .iter()
                .map(|c| c.derivative(c.slowest_parameter()).norm() / dt)
                .fold(f64::INFINITY, f64::min),
            max_speed: curves
                .iter()
                .map(|c| c.derivative(0.0).norm().max(c.derivative(1.0).norm()) / dt)
                .fold(0.0, f64::max),
            segments: segments.len(),
        }
    }
}

/// Flies the receding horizon from start to goal: each window sees only the
/// obstacles in its field of view, the first segment is committed, and the
/// loop ends at the goal or with a status that says why not.
pub fn plan_mission(
    mission: &Mission,
    deadline: Option<Instant>,
) -> Result<MissionResult, PlanError> {
    plan_mission_with_failures(mission, deadline, &|_| false)
}

/// `plan_mission`, with window `i` treated as having found no plan whenever
/// `fails(i)`: a fault-injection drill of the fallback (fly on the
/// commitment, then hold), which must never end without a safe command.
pub fn plan_mission_with_failures(
    mission: &Mission,
    deadline: Option<Instant>,
    fails: &dyn Fn(usize) -> bool,
) -> Result<MissionResult, PlanError> {
    let began = Instant::now();
    mission.validate()?;
    let mut run = MissionRun::new(mission, deadline, fails);
    let budget = mission.step_budget();
    for index in 0..budget {
        if let Some(ending) = run.step(index)? {
            return Ok(run.finish(ending, began));
        }
    }
    let ending = if run.holding() {
        Ending {
            status: MissionStatus::Holding,
            reason: Some(format!(
                "the window budget of {budget} ran out while holding"
            )),
        }
    } else {
        Ending {
            status: MissionStatus::StepBudgetExhausted,
            reason: Some(format!("the goal was not reached within {budget} windows")),
        }
    };
    Ok(run.finish(ending, began))
}
