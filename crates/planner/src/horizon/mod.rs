//! One receding-horizon window, in four phases: it sees (the obstacles in
//! view and the guide, `see`), guesses its starts (`guesses`), solves from
//! each within the time budget (`search`), trying arrivals first when the
//! goal is within reach, and chooses the best feasible plan or reports why
//! there is none. What shapes it is its `config`.

mod config;
mod guesses;
mod search;
mod see;

pub use config::{PlannerConfig, StartPolicy, MAX_SEGMENTS_PER_WINDOW, MAX_VIABILITY_TAIL};
pub(crate) use see::guide_circles;
pub use see::guide_for;

use crate::backup::{Backup, BackupCheck, Patterns};
use crate::bezier::{QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point};
use crate::guidance::{Guidance, GuideCache, GuideMap};
use crate::objectives::Objective;
use crate::obstacles::ObstacleField;
use crate::scp::{BackupSteer, ScpSettings, ScpStats, WindowProblem};
use crate::waypoint::Waypoint;
use crate::PlanError;
use search::{BackupSpec, Search};
use see::{see, Sight};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Where the UAV is when a window is planned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position [x, y], m; must lie outside every obstacle at `time`.
    pub position: Vec2,
    /// Velocity, m/s; `None` leaves the heading and speed free (mission start).
    pub velocity: Option<Vec2>,
    /// Mission time, s.
    pub time: f64,
}

impl State {
    fn validate(&self) -> Result<(), PlanError> {
        require_finite_point("state.position", &self.position)?;
        require_finite("state.time", self.time)?;
        if let Some(v) = self.velocity {
            require_finite_point("state.velocity", &v)?;
            if v.norm() < 1e-9 {
                return Err(invalid(
                    "state.velocity",
                    "must be non-zero: a fixed-wing aircraft cannot hover; omit it to leave the heading free",
                ));
            }
        }
        Ok(())
    }
}

/// One planned segment, flown over [start_time, start_time + duration].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The path, m; its parameter is the fraction of `duration` flown.
    pub curve: QuadBezier,
    /// Mission time at P0, s.
    pub start_time: f64,
    /// Time to fly it, s (`limits.segment_time` for planned segments).
    pub duration: f64,
}

impl Segment {
    /// Mission time at P2, s.
    pub fn end_time(&self) -> f64 {
        self.start_time + self.duration
    }

    /// Exact arc length, m.
    pub fn length(&self) -> f64 {
        self.curve.arc_length()
    }

    /// Mean speed, m/s.
    pub fn speed(&self) -> f64 {
        self.length() / self.duration
    }

    /// Velocity at the segment's end, m/s.
    pub fn end_velocity(&self) -> Vec2 {
        self.curve.derivative(1.0) / self.duration
    }
}

/// Which guess a solve started from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// The previous window shifted by one, plus one segment toward the goal
    /// (the guide's waypoint with guidance) at the objective's cruise length:
    /// the paper appends 0.75 ℓ_max, which the time and energy objectives
    /// then spend SCP iterations stretching.
    Previous,
    /// Toward the goal, turning as fast as allowed.
    GoalDirected,
    /// The paper's guess curving to the right of the goal line (+x for the
    /// paper's diagonal mission).
    CurveRight,
    /// The paper's guess curving to the left (+y for the diagonal mission).
    CurveLeft,
    /// An extra guess at a fixed heading offset from the goal line, rad.
    Fan(f64),
    /// A rescue that turns round as tightly as the limits allow, for a dead
    /// end seen too late to avoid (`turn_back_guesses`): the signed turn per
    /// segment, rad, positive to the left.
    TurnBack(f64),
    /// Following the shortest path around the remembered obstacles.
    Guide,
}

/// One start a window solved, feasible or not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartReport {
    /// The guess it started from.
    pub kind: StartKind,
    /// Segments in the window this start solved (fewer when arriving).
    pub segments: usize,
    /// Its final iterate passed the exact check.
    pub feasible: bool,
    /// Exact objective of its final iterate, cost-to-go included, in the
    /// objective's unit (m, s or J); reported for infeasible ones too.
    pub objective: f64,
    /// This start's SCP counters alone.
    pub stats: ScpStats,
}

/// The outcome of one window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowPlan {
    /// The planned segments; the first is the one to fly.
    pub segments: Vec<Segment>,
    /// The viability tail found beyond them (see
    /// `PlannerConfig::viability_tail`); empty when the plan arrives.
    pub tail: Vec<Segment>,
    /// The verified way to hold after the plan (and its tail): `None` when
    /// the plan arrives, or when backups are off.
    pub backup: Option<Backup>,
    /// The plan ends exactly at the goal.
    pub reaches_goal: bool,
    /// The last segment is shorter than ℓ_min (the arrival fallback).
    pub short_last: bool,
    /// The plan reaches the goal or ends with room to hold (a clear loiter
    /// circle); false when only plans that may lead into a pocket were found.
    pub room_to_hold: bool,
    /// Exact objective of the plan, cost-to-go from its end included, in the
    /// objective's unit (m, s or J).
    pub objective_value: f64,
    /// The start the plan came from.
    pub winning_start: StartKind,
    /// Every start solved, in the order tried (arrivals and rescues too).
    pub starts: Vec<StartReport>,
    /// SCP counters summed over every start.
    pub stats: ScpStats,
    /// Least exact clearance to the obstacles this window saw, m.
    pub min_clearance: f64,
    /// Obstacles the window saw.
    pub obstacles_in_view: usize,
    /// The time budget ran out before every start was tried.
    pub deadline_reached: bool,
    /// The solve budget (`PlannerConfig::solve_budget`) ran out before
    /// every start was tried.
    pub solve_budget_spent: bool,
    /// The cost-to-go this window used: the requested guidance, or `Paper`
    /// when the guide could not be built in time (see `warnings`).
    pub guidance: Guidance,
    /// Anything the planner did other than asked, and why.
    pub warnings: Vec<String>,
    /// Wall-clock time of the whole window, from validation to choice, ms.
    pub wall_time_ms: f64,
}

/// Inputs of one window, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct WindowRequest<'a> {
    /// Where the UAV is now.
    pub state: State,
    /// The mission's goal [x, y], m; must lie outside every static obstacle.
    pub goal: Vec2,
    /// Every obstacle the caller knows: the plan is checked against those in
    /// the field of view, a guide built here routes around every static one.
    pub field: &'a ObstacleField,
    /// What shapes the plan besides the state and the obstacles.
    pub config: &'a PlannerConfig,
    /// The guide built from the remembered map; `None` with shortest-path
    /// guidance builds one from the request's static obstacles.
    pub guide: Option<&'a GuideMap>,
    /// Where a guide the window builds for itself (no `guide` given) is
    /// kept for the next windows over the same map; `None` builds it for
    /// this window alone. The caller owns the cache and its bound: the core
    /// keeps no state between calls.
    pub guide_cache: Option<&'a GuideCache>,
    /// A guess to start from, normally the previous window's look-ahead
    /// segments (its plan without the segment just flown). Only its end
    /// points are used, so a stale or inexact guess is harmless.
    pub warm_start: Option<&'a [Segment]>,
    /// When to stop trying starts and return the best feasible plan found
    /// (also bounding the guide's build); `None` is no time budget.
    pub deadline: Option<Instant>,
    /// Where the window stands on a waypoint route; `None` when the goal
    /// is the mission's own.
    pub leg: Option<Leg>,
    /// With a commitment to fall back on that ends in a verified backup, the
    /// most convex subproblems this window may solve: normally
    /// `PlannerConfig::solve_budget`, less what an earlier attempt at the
    /// same step spent. When they run out it answers with the best plan it
    /// has, or none, and the caller flies on along its commitment. `None`
    /// when there is nothing to fall back on (a mission's first window, or
    /// backups off): answering early without a plan would leave the
    /// aircraft without a safe command, so only the deadline bounds it.
    pub solves_left: Option<usize>,
    /// How far the search of the window before got, when its solve budget
    /// ran out before any start gave a plan (`WindowFailure::resume_after`):
    /// this window tries its warm start and the guide's guess as always,
    /// then carries the rescue on past that many of the other starts (the
    /// fan's included) rather than trying again the ones that just failed
    /// from nearly the same state. 0 searches as usual.
    pub resume_after: usize,
}

/// Where a window of a waypoint route stands toward its next waypoint
/// (see `waypoint`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// A waypoint the planned segments must pass within its acceptance
    /// radius on the way to the goal.
    pub via: Option<Waypoint>,
    /// The goal is a waypoint, not the mission's own goal: head for it,
    /// never land on it (an arrival window has no backup beyond it).
    pub goal_is_waypoint: bool,
}

/// Plans one window. Every returned plan has passed the exact check against
/// the obstacles in view; when no start yields such a plan the answer is
/// `PlanError::Infeasible`, never a path that breaks a limit.
pub fn plan_window(req: &WindowRequest) -> Result<WindowPlan, PlanError> {
    plan_window_accounted(req).map_err(|failure| failure.error)
}

/// A window that found no plan, with the work it spent looking, so that a
/// mission's per-window statistics count failed windows too.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowFailure {
    /// Why there is no plan: `Deadline` when the budget ran out first,
    /// `Infeasible` when every start failed, or the input refused.
    pub error: PlanError,
    /// SCP counters summed over every start tried.
    pub stats: ScpStats,
    /// Starts solved before giving up.
    pub starts_tried: usize,
    /// Obstacles within the field of view; 0 when the input was refused.
    pub obstacles_in_view: usize,
    /// When the solve budget ran out before every start was tried, where
    /// the next window should carry the rescue on
    /// (`WindowRequest::resume_after`); `None` when it did not.
    pub resume_after: Option<usize>,
}

impl From<PlanError> for WindowFailure {
    fn from(error: PlanError) -> Self {
        WindowFailure {
            error,
            stats: ScpStats::default(),
            starts_tried: 0,
            obstacles_in_view: 0,
            resume_after: None,
        }
    }
}

/// `plan_window`, keeping the effort of a failed search.
// One failure per window, moved once to its caller: boxing it buys nothing.
#[allow(clippy::result_large_err)]
pub fn plan_window_accounted(req: &WindowRequest) -> Result<WindowPlan, WindowFailure> {
    let began = Instant::now();
    validate(req)?;
    let mut sight = see(req);
    let mut warnings: Vec<String> = sight.warning.take().into_iter().collect();
    let base = base_problem(req, &sight);
    let backup = backup_spec(req, &sight);
    let mut search = Search::new(
        req.deadline,
        req.solves_left.unwrap_or(usize::MAX),
        req.config.limits.loiter_radius(),
        backup,
    );
    // A waypoint still out of reach is headed for, never landed on.
    if !req.leg.is_some_and(|l| l.goal_is_waypoint) {
        arrive(req, &base, &mut search);
    }
    let arrivals = search.reports.len();
    recede(req, &base, &mut search, &mut warnings);
    choose(req, &sight, search, warnings, began, arrivals)
}

/// Checks the request before any work; the error names the first input out
/// of range.
fn validate(req: &WindowRequest) -> Result<(), PlanError> {
    req.config.validate()?;
    req.state.validate()?;
    require_finite_point("goal", &req.goal)?;
    req.field.validate()?;
    req.field
        .validate_grid(req.state.time, req.config.limits.segment_time)?;
    if let Some(id) = req.field.covering(req.state.position, req.state.time) {
        return Err(invalid(
            "state.position",
            format!("lies inside {}", id.field()),
        ));
    }
    let field = req.field;
    let static_cover = field
        .obstacles
        .iter()
        .zip(&field.ids)
        .find(|(o, _)| o.is_static() && (o.center - req.goal).norm() <= o.radius);
    if let Some((_, id)) = static_cover {
        return Err(invalid("goal", format!("lies inside {}", id.field())));
    }
    Ok(())
}

/// The receding problem of the window (m segments and the tail from the
/// state, against what it sees); arrivals and rescues are variants of it.
fn base_problem<'s>(req: &WindowRequest, sight: &'s Sight) -> WindowProblem<'s> {
    let config = req.config;
    let limits = config.limits;
    // With backups the holding circle is the backup's own pattern, kept
    // inside the sensed disk and steered toward harder.
    let steer = config.backup.then(|| BackupSteer {
        patterns: Patterns::new(&limits),
        sensed: sight.sensed,
    });
    let mut settings = config.scp;
    if steer.is_some() {
        settings.loiter_weight = settings.backup_weight;
    }
    WindowProblem {
        start: req.state.position,
        start_tangent: req.state.velocity.map(|v| v * (0.5 * limits.segment_time)),
        start_time: req.state.time,
        segments: config.segments_per_window,
        tail: config.viability_tail,
        goal: req.goal,
        terminal: false,
        via: req.leg.and_then(|l| l.via),
        short_last: false,
        obstacles: &sight.view.obstacles,
        keepouts: &sight.view.keepouts,
        zones: &sight.view.zones,
        guide: sight.guide(),
        limits,
        cost: config.cost(),
        settings,
        loiter_radius: config.room_to_hold.then(|| limits.loiter_radius()),
        backup: steer,
    }
}

/// How this window checks backups: against what it sees, for the
/// configured horizon; `None` when backups are off.
fn backup_spec<'s>(req: &WindowRequest, sight: &'s Sight) -> Option<BackupSpec<'s>> {
    let config = req.config;
    if !config.backup {
        return None;
    }
    Some(BackupSpec {
        check: BackupCheck {
            obstacles: &sight.backup_view.obstacles,
            keepouts: &sight.backup_view.keepouts,
            zones: &sight.backup_view.zones,
            sensed: sight.sensed,
            horizon: config.hold_horizon,
            deadline: req.deadline,
        },
        patterns: Patterns::new(&config.limits),
    })
}

/// Arrival: when the goal is within reach, plan k ≤ m segments that end
/// exactly at it, each within [ℓ_min, ℓ_max]; the shortest-time k first.
fn arrive(req: &WindowRequest, base: &WindowProblem, search: &mut Search) {
    let limits = req.config.limits;
    // The arrival test uses the way round, not the straight line, so a goal
    // behind a wall is not tried as a terminal window.
    let distance = base
        .to_go(req.state.position)
        .distance_from(req.state.position);
    if distance <= req.config.segments_per_window as f64 * limits.max_length {
        let k_lo = ((distance / limits.max_length).ceil() as usize).max(1);
        for short_last in [false, true] {
            // The shorter last segment is only a fallback when no full-length
            // arrival exists and the goal is closer than ℓ_min.
            if short_last && (search.best.is_some() || distance >= limits.min_length) {
                break;
            }
            arrive_in(req, base, search, k_lo, short_last);
        }
    }
}

/// Arrivals in k = `k_lo`.. m segments, with the shorter last segment or
/// not, stopping as soon as the policy is content.
fn arrive_in(
    req: &WindowRequest,
    base: &WindowProblem,
    search: &mut Search,
    k_lo: usize,
    short_last: bool,
) {
    let config = req.config;
    let m = config.segments_per_window;
    let k_hi = (k_lo + 1).min(m);
    let lazy = config.start_policy == StartPolicy::FirstFeasible;
    // More segments than k_hi only when no quicker arrival exists:
    // from close to the goal at a bad angle, the way in is a loop.
    for k in k_lo..=m {
        if k > k_hi && search.best.is_some() {
            break;
        }
        let problem = WindowProblem {
            segments: k,
            terminal: true,
            short_last,
            loiter_radius: None,
            backup: None,
            ..base.clone()
        };
        // Arrival windows are cheap to get right: stop at the first
        // feasible start for each segment count.
        let starts = guesses::arriving(&problem, config, req.warm_start);
        search.solve(&problem, starts, true, config.room_to_hold);
        if search.best.is_some() && (lazy || config.objective == Objective::Time) {
            break;
        }
    }
}

/// The receding window, unless an arrival settled it: with the tail, then
/// without it when the caller has nothing else to fly, each rescued by the
/// fan when every regular start fails.
fn recede(
    req: &WindowRequest,
    base: &WindowProblem,
    search: &mut Search,
    warnings: &mut Vec<String>,
) {
    if search.settled() || search.out_of_work() {
        return;
    }
    let config = req.config;
    let lazy = config.start_policy == StartPolicy::FirstFeasible;
    // With a tail, a plan that can go on is sought first. If there is
    // none and the caller has a previous plan to fly on along (the warm
    // start), the window fails so that it keeps to that plan, which could
    // go on: on the benchmark, taking a plan without the tail there
    // instead led into more dead ends (more missions failed).
    // Without one, a plan without the tail beats none, and says so.
    let can_fly_on = req.warm_start.is_some_and(|w| !w.is_empty());
    let mut tails = vec![base.tail];
    if base.tail > 0 && !can_fly_on {
        tails.push(0);
    }
    for tail in tails {
        if search.best.is_some() || search.out_of_work() {
            break;
        }
        let problem = WindowProblem {
            tail,
            ..base.clone()
        };
        let starts = guesses::receding(&problem, config, req.warm_start);
        if req.resume_after > 0 {
            resume(problem, config, search, starts, req.resume_after);
        } else {
            search.solve(&problem, starts, lazy, config.room_to_hold);
            // The fan is a rescue for feasibility only: sought for room to
            // hold as well, its wide guesses buy safe ends with long detours.
            if search.best.is_none() && !search.out_of_work() {
                rescue(problem, config, search);
            }
        }
        if tail < base.tail && search.best.is_some() {
            warnings.push(format!(
                "viability_tail: no plan that can go on for {} more segment(s) was found; this one may lead where no later window can",
                base.tail
            ));
        }
    }
}

/// `problem` as the fan of rescue starts solves it: many extra starts,
/// each given fewer iterations, since a rescue that needs more is rarely
/// found by a fan guess anyway.
fn fan_problem<'s>(problem: &WindowProblem<'s>) -> WindowProblem<'s> {
    WindowProblem {
        settings: ScpSettings {
            max_iterations: problem.settings.max_iterations.min(12),
            ..problem.settings
        },
        ..problem.clone()
    }
}

/// Solves `problem` from the fan of rescue starts.
fn rescue(problem: WindowProblem, config: &PlannerConfig, search: &mut Search) {
    let fan = fan_problem(&problem);
    let starts = guesses::ranked_fan_guesses(&fan, config);
    search.solve(&fan, starts, true, config.room_to_hold);
}

/// The warm start and the guide's guess lead every window's receding
/// search; the rescue carried on across windows cycles through the rest.
fn leads(kind: &StartKind) -> bool {
    matches!(kind, StartKind::Previous | StartKind::Guide)
}

/// The receding search of a window carrying on the rescue of the one
/// before (`WindowRequest::resume_after`): the leading starts first, then
/// the other regular starts and the fan as one cycle, from `resume_after`
/// on and round, stopping at the first plan.
fn resume(
    problem: WindowProblem,
    config: &PlannerConfig,
    search: &mut Search,
    starts: Vec<(StartKind, Vec<f64>)>,
    resume_after: usize,
) {
    let fan = fan_problem(&problem);
    let (lead, rest): (Vec<_>, Vec<_>) = starts.into_iter().partition(|(k, _)| leads(k));
    search.solve(&problem, lead, true, config.room_to_hold);
    let cycle = resumed_cycle(rest, guesses::fan_guesses(&fan, config), resume_after);
    // Consecutive starts of one kind are solved together, each kind with
    // its own settings.
    let mut at = 0;
    while at < cycle.len() && search.best.is_none() && !search.out_of_work() {
        let is_fan = cycle[at].0;
        let end = (at..cycle.len())
            .find(|&j| cycle[j].0 != is_fan)
            .unwrap_or(cycle.len());
        let group = cycle[at..end].iter().map(|(_, g)| g.clone()).collect();
        search.solve(
            if is_fan { &fan } else { &problem },
            group,
            true,
            config.room_to_hold,
        );
        at = end;
    }
}

/// The cycle a carried-on rescue goes through: the regular starts after the
/// leading ones, then the fan's (tagged `true`), begun `resume_after` in
/// and wrapped round, so that every guess is tried again in time.
fn resumed_cycle<G>(rest: Vec<G>, fan: Vec<G>, resume_after: usize) -> Vec<(bool, G)> {
    let mut cycle: Vec<(bool, G)> = rest
        .into_iter()
        .map(|g| (false, g))
        .chain(fan.into_iter().map(|g| (true, g)))
        .collect();
    let len = cycle.len().max(1);
    cycle.rotate_left(resume_after % len);
    cycle
}

/// Where the next window should carry the rescue on, should this one end
/// without a plan: past the receding starts it tried beyond the leading
/// ones (`reports` after the arrivals' `arrivals`), counted from where it
/// began.
fn carried_on(req: &WindowRequest, reports: &[StartReport], arrivals: usize) -> usize {
    let tried = reports[arrivals..]
        .iter()
        .filter(|r| !leads(&r.kind))
        .count();
    req.resume_after.saturating_add(tried)
}

/// The choose phase: the best feasible plan the search found, as segments
/// to fly, or the failure with the work it spent and, when the solve budget
/// cut it short, where the next window carries the rescue on (counted from
/// the reports after the first `arrivals`).
#[allow(clippy::result_large_err)] // as `plan_window_accounted`'s
fn choose(
    req: &WindowRequest,
    sight: &Sight,
    search: Search,
    warnings: Vec<String>,
    began: Instant,
    arrivals: usize,
) -> Result<WindowPlan, WindowFailure> {
    let Search {
        best,
        reports,
        stats,
        deadline_reached,
        budget_spent,
        ..
    } = search;
    let Some(best) = best else {
        let why = if deadline_reached {
            Unfinished::Deadline
        } else if budget_spent {
            Unfinished::SolveBudget(req.solves_left.unwrap_or(usize::MAX))
        } else {
            Unfinished::Finished
        };
        let mut failed = failure(why, reports.len(), stats, sight.view.len());
        if let Unfinished::SolveBudget(_) = why {
            failed.resume_after = Some(carried_on(req, &reports, arrivals));
        }
        return Err(failed);
    };
    let mut segments = timed_segments(&best.curves, req.state.time, req.config.limits.segment_time);
    let tail = segments.split_off(best.planned);
    Ok(WindowPlan {
        segments,
        tail,
        backup: best.backup,
        reaches_goal: best.terminal,
        short_last: best.short_last,
        room_to_hold: best.holds,
        objective_value: best.objective,
        winning_start: best.kind,
        starts: reports,
        stats,
        min_clearance: best.min_clearance,
        obstacles_in_view: sight.view.len(),
        deadline_reached,
        solve_budget_spent: budget_spent,
        guidance: if sight.guide().is_some() {
            Guidance::ShortestPath
        } else {
            Guidance::Paper
        },
        warnings,
        wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
    })
}

/// What stopped a search before it had tried every start.
#[derive(Clone, Copy)]
enum Unfinished {
    /// Every start was tried.
    Finished,
    /// The time budget ran out.
    Deadline,
    /// The solve budget of this many subproblems ran out.
    SolveBudget(usize),
}

/// A window without a plan: a deadline error when the time budget ran out
/// first, else infeasible, saying whether the solve budget cut it short.
fn failure(
    why: Unfinished,
    starts_tried: usize,
    stats: ScpStats,
    obstacles_in_view: usize,
) -> WindowFailure {
    let reason = match why {
        Unfinished::Deadline => {
            "the time budget ran out before any start reached a feasible plan".to_string()
        }
        Unfinished::SolveBudget(budget) => format!(
            "the solve budget of {budget} subproblems ran out after {starts_tried} starting guesses, none of which reached a plan that clears the {obstacles_in_view} obstacles in view within the flight limits (and, short of the goal, ends in a verified backup); fly on along the previous plan"
        ),
        Unfinished::Finished => format!(
            "none of {starts_tried} starting guesses converged to a plan that clears the {obstacles_in_view} obstacles in view within the flight limits (and, with backups on and short of the goal, ends in a verified backup inside the sensed space)"
        ),
    };
    let error = match why {
        Unfinished::Deadline => PlanError::Deadline { reason },
        _ => PlanError::Infeasible { reason },
    };
    WindowFailure {
        error,
        stats,
        starts_tried,
        obstacles_in_view,
        resume_after: None,
    }
}

/// A chain as segments flown one after another from `start_time`, each
/// over `dt`.
pub(crate) fn timed_segments(curves: &[QuadBezier], start_time: f64, dt: f64) -> Vec<Segment> {
    curves
        .iter()
        .enumerate()
        .map(|(i, c)| Segment {
            curve: *c,
            start_time: start_time + i as f64 * dt,
            duration: dt,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::resumed_cycle;

    #[test]
    fn a_carried_on_rescue_begins_where_the_last_stopped_and_wraps_round() {
        let from = |after| resumed_cycle(vec!['a', 'b', 'c'], vec!['x', 'y'], after);
        let (a, b, c, x, y) = (
            (false, 'a'),
            (false, 'b'),
            (false, 'c'),
            (true, 'x'),
            (true, 'y'),
        );
        assert_eq!(from(0), [a, b, c, x, y]);
        assert_eq!(from(4), [y, a, b, c, x]);
        // Past the end it wraps: every guess comes round again.
        assert_eq!(from(7), from(2));
        assert!(resumed_cycle(Vec::<char>::new(), vec![], 3).is_empty());
    }
}
