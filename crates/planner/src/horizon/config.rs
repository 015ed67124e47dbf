//! What shapes a window's plan besides the state and the obstacles, and
//! its bounds.

use crate::aircraft::Aircraft;
use crate::error::{invalid, require_finite};
use crate::guidance::Guidance;
use crate::objectives::{CostContext, Objective};
use crate::scp::ScpSettings;
use crate::{Limits, PlanError};
use serde::{Deserialize, Serialize};

/// Everything that shapes a plan besides the state and the obstacles.
#[derive(Debug, Clone, Copy)]
pub struct PlannerConfig {
    /// Segment duration, length (hence speed) and turn-radius limits.
    pub limits: Limits,
    /// Drag and efficiency model; only the energy objective uses it.
    pub aircraft: Aircraft,
    /// What each window minimises.
    pub objective: Objective,
    /// m, the segments planned per window (the first is flown).
    pub segments_per_window: usize,
    /// Obstacles whose boundary is farther than this from the UAV are not
    /// seen, m. `None` means the paper's m·ℓ_max.
    pub field_of_view: Option<f64>,
    /// Added to every obstacle radius, m.
    pub safety_margin: f64,
    /// Whether a window solves all its regular starts or stops at the first
    /// feasible one.
    pub start_policy: StartPolicy,
    /// Straight-line cost-to-go (the paper) or shortest path around the
    /// remembered static obstacles.
    pub guidance: Guidance,
    /// Prefer plans that end with room to hold (soft term in the SCP, then
    /// the choice among the regular starts). Off by default: it costs SCP
    /// iterations, more starts and some objective, though with shortest-path
    /// guidance it raises arrival on the trap and dense fields
    /// (docs/benchmarks.md, study 8, measures both).
    pub room_to_hold: bool,
    /// Unscored segments each window must also find flyable beyond its m,
    /// so that it does not end where no next window can go on (recursive
    /// feasibility against the obstacles in view). 0 is the paper.
    pub viability_tail: usize,
    /// Every receding plan must end in a verified backup (`crate::backup`):
    /// a way to hold inside sensed space, clear of everything known. Off is
    /// the paper's method, whose windows may end where no next one can go on.
    pub backup: bool,
    /// How long past a plan's end its backup must stay clear of every known
    /// moving obstacle, s; at least one lap of the holding pattern is always
    /// checked. Static obstacles are cleared for every lap, forever.
    pub hold_horizon: f64,
    /// The most convex subproblems a window solves, over all its starts,
    /// when it has a commitment with a verified backup to fall back on
    /// (backups on, not the mission's first window, and not yet a fleet
    /// member's window). When they run out
    /// the window answers with the best verified plan it has, or with none:
    /// a mission then flies on along its commitment, whose verified backup
    /// leaves the aircraft safe while later windows look on. This bounds a window's work by a count, the same on every
    /// machine, where the deadline bounds it by the clock.
    pub solve_budget: usize,
    /// Iteration cap, trust region, margins and stopping rules of each
    /// window's SCP.
    pub scp: ScpSettings,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            limits: Limits::default(),
            aircraft: Aircraft::default(),
            objective: Objective::Length,
            segments_per_window: 3,
            field_of_view: None,
            safety_margin: 0.0,
            start_policy: StartPolicy::FirstFeasible,
            guidance: Guidance::ShortestPath,
            room_to_hold: false,
            viability_tail: 0,
            backup: true,
            hold_horizon: 10.0,
            solve_budget: DEFAULT_SOLVE_BUDGET,
            scp: ScpSettings::default(),
        }
    }
}

/// How many starting guesses a window solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartPolicy {
    /// The paper's three starts (and the guide's), always all of them, best
    /// feasible kept; the fan of extra starts only when all fail.
    Paper,
    /// The same starts in the same order (warm start first), stopping at the
    /// first feasible one. The default: far less work per window, and it
    /// arrives at least as often (docs/benchmarks.md, studies 1 and 8,
    /// measure both).
    FirstFeasible,
}

/// What `PlannerConfig::solve_budget` is by default.
pub const DEFAULT_SOLVE_BUDGET: usize = 40;

/// Maximum number of segments a window may plan.
pub const MAX_SEGMENTS_PER_WINDOW: usize = 8;

/// Maximum length of the viability tail, segments.
pub const MAX_VIABILITY_TAIL: usize = 3;

impl PlannerConfig {
    /// How far the UAV sees, m: `field_of_view`, or by default the
    /// paper's m·ℓ_max, the farthest a window's plan can reach, and with
    /// backups also the diameter of the smallest holding pattern beyond
    /// it: a backup must lie in sensed space, and a plan that may end at
    /// the edge of what was seen would leave it no room to turn.
    pub fn field_of_view(&self) -> f64 {
        self.field_of_view.unwrap_or_else(|| {
            let reach = self.segments_per_window as f64 * self.limits.max_length;
            let room = self
                .backup
                .then(|| crate::backup::Patterns::new(&self.limits).smallest())
                .flatten()
                .map_or(0.0, |(_, extent)| 2.0 * extent);
            reach + room
        })
    }

    /// The first setting out of its range, as `PlanError::InvalidInput`.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.limits.validate()?;
        self.aircraft.validate()?;
        if !(1..=MAX_SEGMENTS_PER_WINDOW).contains(&self.segments_per_window) {
            return Err(invalid(
                "segments_per_window",
                format!(
                    "must be in 1..={MAX_SEGMENTS_PER_WINDOW}, got {}",
                    self.segments_per_window
                ),
            ));
        }
        if self.viability_tail > MAX_VIABILITY_TAIL {
            return Err(invalid(
                "viability_tail",
                format!(
                    "must be in 0..={MAX_VIABILITY_TAIL}, got {}",
                    self.viability_tail
                ),
            ));
        }
        if let Some(f) = self.field_of_view {
            crate::error::require_positive("field_of_view", f)?;
        }
        require_finite("safety_margin", self.safety_margin)?;
        crate::bounds::HOLD_HORIZON.check(self.hold_horizon)?;
        crate::bounds::SOLVE_BUDGET.check_count(self.solve_budget)?;
        if self.backup
            && crate::backup::Patterns::new(&self.limits)
                .smallest()
                .is_none()
        {
            return Err(invalid(
                "limits",
                "admit no closed holding pattern (segment lengths, turn radius and speeds leave no flyable loop), so no plan can carry a backup; set backup to false to plan without one",
            ));
        }
        if self.safety_margin < 0.0 {
            return Err(invalid("safety_margin", "must be ≥ 0"));
        }
        Ok(())
    }

    /// The objective this configuration scores plans by.
    pub fn cost(&self) -> CostContext {
        CostContext {
            objective: self.objective,
            aircraft: self.aircraft,
            optimal_energy_per_metre: self.aircraft.optimal_cruise().1,
            max_speed: self.limits.max_speed(),
            segment_time: self.limits.segment_time,
        }
    }
}
