//! Fleets: many aircraft planned together, each kept `separation` metres
//! from the others' flights, backups included, in continuous time.
//!
//! **One fleet window.** The aircraft are planned one at a time, highest
//! priority first (ASTM F3548's order; ties in the order given). Each is
//! planned against the others as keep-out discs of radius `separation`
//! along their flights (`keepout`):
//! - those already planned in this step: what they are now committed to
//!   (their new plan and backup, or the commitment they flew on with);
//! - those not yet planned: their previous commitment one segment on,
//!   which they can always keep to.
//!
//! Pairs whose altitude bands do not overlap are not deconflicted. An
//! aircraft that has no commitment yet (no previous plan, and its first
//! window failed) has not departed: it waits where it is and is nobody's
//! traffic.
//!
//! **The invariant.** After every fleet window, the flights the aircraft
//! are committed to are pairwise at least `separation` apart at every
//! instant, backups included, for all time (until a flight that arrives
//! ends), even when some windows fail. Proof, by induction over steps:
//! take a pair a, b with a planned first.
//! - If b found a new plan, b was checked against a's final commitment,
//!   whatever it is.
//! - If b's window failed, b keeps its previous commitment one segment on,
//!   which is what a was checked against if a found a new plan.
//! - If both failed, both keep their previous commitments, which were
//!   separated after the previous step (the hypothesis); flying on by one
//!   segment changes neither.
//!
//! Each check is the exact one of `Keepout::clear_of_flight` (plan and
//! backup, laps compared over their common period), and a failed
//! aircraft's commitment is checked again, against everything in view now,
//! before it is flown on. At the first step no aircraft has a commitment,
//! and the statement holds for the ones that depart.

pub mod doc;
mod mission;
mod route;

pub use mission::{
    plan_fleet_mission, Closest, FleetAircraft, FleetMission, FleetMissionResult, MemberResult,
    MemberStatus, StepReport,
};

use crate::backup::still_clear;
use crate::bezier::Vec2;
use crate::error::{invalid, require_finite, require_finite_point};
use crate::guidance::{GuideCache, GuideMap};
use crate::horizon::{plan_window_accounted, Leg, PlannerConfig, State, WindowPlan, WindowRequest};
use crate::keepout::Keepout;
use crate::mission::Committed;
use crate::obstacles::{ObstacleField, ObstacleId, ObstacleKind};
use crate::waypoint::Waypoint;
use crate::PlanError;
use std::time::Instant;

/// The separation a fleet keeps when none is given, m.
pub const DEFAULT_SEPARATION: f64 = 10.0;

/// One aircraft of a fleet window.
#[derive(Debug, Clone)]
pub struct Member {
    /// Where it is now; every member's `time` is the window's.
    pub state: State,
    /// Where it is going, m.
    pub goal: Vec2,
    /// Higher is planned first.
    pub priority: i64,
    /// Its altitude band [lower, upper], m; `None` is every altitude.
    pub altitude: Option<[f64; 2]>,
    /// How it is planned (its objective, limits, backups).
    pub config: PlannerConfig,
    /// What it was committed to when this step began, its first segment
    /// the one flown last (ending at `state`); `None` before it departs.
    pub previous: Option<Committed>,
    /// It has given up making progress (its mission holds): it keeps to
    /// its commitment, its holding pattern, without planning, and stays
    /// everyone else's traffic.
    pub holding: bool,
    /// Where it stands on its waypoint route; `None` when `goal` is its
    /// mission's own (see `waypoint`).
    pub route: Option<RouteLeg>,
}

/// A fleet aircraft's place on its waypoint route: `goal` is its next
/// waypoint, never landed on, and once that is within reach its windows
/// first try to pass it on the way to the point after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteLeg {
    /// The waypoint within reach, the point after it, and whether that is a
    /// waypoint too; `None` while the waypoint is out of reach.
    pub pass: Option<(Waypoint, Vec2, bool)>,
}

/// What became of one aircraft in a fleet window.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// A new plan was found; it is now committed to it.
    Planned(Box<WindowPlan>),
    /// No new plan was found; it flies on along its previous commitment,
    /// which still verifies.
    FlewOn,
    /// No plan and no commitment yet: it has not departed.
    Waiting,
    /// No new plan, and its previous commitment no longer verifies against
    /// what is in view: it has no safe command.
    NoSafePlan,
}

/// One aircraft's result in a fleet window.
#[derive(Debug, Clone)]
pub struct MemberStep {
    /// What became of it.
    pub outcome: Outcome,
    /// What it is committed to now, its first segment the one to fly next;
    /// `None` when waiting or without a safe plan.
    pub commitment: Option<Committed>,
    /// Why its window found no plan, when it did not.
    pub error: Option<PlanError>,
    /// Its place in the planning order, from 0.
    pub order: usize,
    /// Other aircraft it was deconflicted from.
    pub traffic: usize,
    /// Its window's wall-clock time, ms.
    pub wall_time_ms: f64,
}

/// A fleet window's inputs.
pub struct FleetWindow<'a> {
    /// The aircraft, in the order their results are given.
    pub members: &'a [Member],
    /// The obstacles every aircraft shares.
    pub field: &'a ObstacleField,
    /// The least distance between any two aircraft, m.
    pub separation: f64,
    /// Each aircraft's own guide (its mission's map memory), index for
    /// index; an aircraft without one has its window's guide from
    /// `guide_cache`, built around every shared static obstacle.
    pub guides: &'a [Option<&'a GuideMap>],
    /// Where the windows keep the guides they build.
    pub guide_cache: Option<&'a GuideCache>,
    /// When every window stops trying starts.
    pub deadline: Option<Instant>,
    /// Aircraft whose window is treated as failed (fault injection).
    pub fails: &'a dyn Fn(usize) -> bool,
}

/// Refuses a fleet that cannot be deconflicted as asked, naming the field.
fn validate(w: &FleetWindow) -> Result<(), PlanError> {
    require_finite("separation", w.separation)?;
    if w.separation <= 0.0 {
        return Err(invalid(
            "separation",
            format!("must be > 0, got {}", w.separation),
        ));
    }
    let Some(first) = w.members.first() else {
        return Ok(());
    };
    for (i, m) in w.members.iter().enumerate() {
        let at = |f: &str| format!("aircraft[{i}].{f}");
        m.config
            .validate()
            .map_err(|e| rename(e, &format!("aircraft[{i}]")))?;
        if !m.config.backup {
            return Err(invalid(
                at("backup"),
                "must be true: a fleet is deconflicted through every aircraft's backup",
            ));
        }
        require_finite_point(|| at("goal"), &m.goal)?;
        let (dt, dt0) = (
            m.config.limits.segment_time,
            first.config.limits.segment_time,
        );
        if (dt - dt0).abs() > 1e-12 * dt0 {
            return Err(invalid(
                at("limits.segment_time"),
                format!("every aircraft of a fleet flies segments of one duration ({dt0} s), got {dt} s"),
            ));
        }
        if (m.state.time - first.state.time).abs() > 1e-9 * (1.0 + first.state.time.abs()) {
            return Err(invalid(
                at("state.time"),
                format!(
                    "every aircraft of a fleet window is planned at one time ({} s), got {} s",
                    first.state.time, m.state.time
                ),
            ));
        }
        if let Some([lo, hi]) = m.altitude {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(invalid(
                    at("altitude"),
                    format!("must be finite [lower, upper] with lower ≤ upper, got [{lo}, {hi}]"),
                ));
            }
        }
    }
    Ok(())
}

/// An error inside one aircraft's settings, named by its place in the fleet.
fn rename(e: PlanError, prefix: &str) -> PlanError {
    match e {
        PlanError::InvalidInput { field, reason } => PlanError::InvalidInput {
            field: format!("{prefix}.{field}"),
            reason,
        },
        other => other,
    }
}

/// Whether two altitude bands share an altitude (no band is every one).
fn bands_overlap(a: Option<[f64; 2]>, b: Option<[f64; 2]>) -> bool {
    match (a, b) {
        (Some([a0, a1]), Some([b0, b1])) => a0 <= b1 && b0 <= a1,
        _ => true,
    }
}

/// The order the aircraft are planned in: priority, highest first, then
/// as given.
pub fn planning_order(members: &[Member]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..members.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(members[i].priority));
    order
}

/// Plans one fleet window: every aircraft in priority order, each against
/// the others' flights (see the module comment for what it is kept from
/// and why the fleet stays separated). Answers in the members' order.
pub fn plan_fleet_window(w: &FleetWindow) -> Result<Vec<MemberStep>, PlanError> {
    validate(w)?;
    let n = w.members.len();
    // What each aircraft is committed to as the step goes on: first its
    // previous commitment one segment on, then what its window decided.
    let mut committed: Vec<Option<Committed>> = w
        .members
        .iter()
        .map(|m| m.previous.as_ref().and_then(|p| p.advanced()))
        .collect();
    let mut steps: Vec<Option<MemberStep>> = vec![None; n];
    for (order, i) in planning_order(w.members).into_iter().enumerate() {
        let field = field_for(w, i, &committed);
        let traffic = field.keepouts.len();
        let mut step = plan_member(w, i, &field);
        step.order = order;
        step.traffic = traffic;
        committed[i] = step.commitment.clone();
        steps[i] = Some(step);
    }
    Ok(steps.into_iter().flatten().collect())
}

/// The shared obstacles plus every other aircraft's flight as a keep-out
/// disc, for aircraft `i`.
fn field_for(w: &FleetWindow, i: usize, committed: &[Option<Committed>]) -> ObstacleField {
    let mut field = w.field.clone();
    let me = &w.members[i];
    for (j, c) in committed.iter().enumerate() {
        let Some(c) = c else { continue };
        if j == i || !bands_overlap(me.altitude, w.members[j].altitude) {
            continue;
        }
        let id = ObstacleId {
            kind: ObstacleKind::Aircraft,
            index: j,
        };
        field.push_keepout(Keepout::aircraft(c.flight(), w.separation), id);
    }
    field
}

/// Plans aircraft `i` against `field`; without a plan, flies on along its
/// commitment if that still verifies.
fn plan_member(w: &FleetWindow, i: usize, field: &ObstacleField) -> MemberStep {
    let began = Instant::now();
    let m = &w.members[i];
    let req = WindowRequest {
        state: m.state,
        goal: m.goal,
        field,
        config: &m.config,
        guide: w.guides.get(i).copied().flatten(),
        guide_cache: w.guide_cache,
        warm_start: m
            .previous
            .as_ref()
            .map(|p| p.plan_rest())
            .filter(|rest| !rest.is_empty()),
        deadline: w.deadline,
        leg: m.route.map(|_| Leg {
            via: None,
            goal_is_waypoint: true,
        }),
        // No solve budget binds a fleet member: in measurement, budgeted
        // windows in a congested crossing flew on until members gave up
        // and held, also with each member's rescue carried on from step
        // to step (`resume_after`), so the member is bounded by the
        // deadline alone.
        solves_left: None,
        resume_after: 0,
    };
    let passing = m
        .route
        .and_then(|r| r.pass)
        .map(|(waypoint, next, next_is_waypoint)| WindowRequest {
            goal: next,
            // The guide to the point after the waypoint, from the cache.
            guide: None,
            leg: Some(Leg {
                via: Some(waypoint),
                goal_is_waypoint: next_is_waypoint,
            }),
            ..req
        });
    let planned = if m.holding {
        Err(PlanError::Infeasible {
            reason: "holding: its mission gave up making progress".into(),
        })
    } else if (w.fails)(i) {
        Err(PlanError::Infeasible {
            reason: "failure injected".into(),
        })
    } else {
        // Passing the waypoint first; without a plan that does, heading for it.
        passing
            .and_then(|p| plan_window_accounted(&p).ok())
            .map_or_else(|| plan_window_accounted(&req).map_err(|f| f.error), Ok)
    };
    let wall_time_ms = || began.elapsed().as_secs_f64() * 1e3;
    let step = |outcome, commitment, error| MemberStep {
        outcome,
        commitment,
        error,
        order: 0,
        traffic: 0,
        wall_time_ms: wall_time_ms(),
    };
    let error = match planned {
        Ok(plan) => {
            let commitment = Committed::from_plan(&plan);
            return step(Outcome::Planned(Box::new(plan)), Some(commitment), None);
        }
        Err(e) => e,
    };
    let fallback = m.previous.as_ref().and_then(|p| p.advanced());
    match fallback {
        None => step(Outcome::Waiting, None, Some(error)),
        Some(rest) => {
            let clear = still_clear(rest.chain(), &m.state, field, &m.config, rest.short_last());
            if clear {
                step(Outcome::FlewOn, Some(rest), Some(error))
            } else {
                step(Outcome::NoSafePlan, None, Some(error))
            }
        }
    }
}
