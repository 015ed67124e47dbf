//! The fleet's documents: a fleet window (`POST /fleet/plan`,
//! `uavplan.plan_fleet_window`) and a fleet mission (`POST /fleet/missions`,
//! `uavplan.plan_fleet_mission`, `uavplan fleet FILE.json`).
//!
//! A fleet document is the single-aircraft document plus the fleet's own
//! fields: `aircraft` (the list), `separation`, and `aircraft_model` (what a
//! single document calls `aircraft`, the drag model). Everything else is
//! parsed by the single document itself (a window request's, a scenario's),
//! so its defaults, bounds and error paths are the same. Fields that belong
//! to one aircraft (`state`, `goal`, `start`, a warm start) are refused at
//! the top level, naming where they go.

use super::mission::{FleetAircraft, FleetMission, FleetMissionResult, MemberStatus};
use super::{plan_fleet_window, FleetWindow, Member, MemberStep, Outcome, DEFAULT_SEPARATION};
use crate::api::{parse_value, MetricsDoc, SegmentDoc, StateDoc, WindowRequestDoc};
use crate::backup::Backup;
use crate::bezier::Vec2;
use crate::error::invalid;
use crate::guidance::GuideCache;
use crate::horizon::{PlannerConfig, Segment, State};
use crate::limits::Limits;
use crate::mission::Committed;
use crate::objectives::Objective;
use crate::scenario::Scenario;
use crate::PlanError;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::time::Instant;

/// The most aircraft one fleet document may hold: each is planned against
/// all the others, so the work grows with the square of the count.
pub const MAX_FLEET: usize = 500;

/// One aircraft of a fleet window.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowMemberDoc {
    /// The caller's name for it, echoed in the answer; unique in the fleet.
    pub id: String,
    /// Where it is now; every aircraft's `time` is the same.
    pub state: StateDoc,
    /// Where it is going [x, y], m.
    pub goal: [f64; 2],
    /// Higher is planned first (ASTM F3548); ties in list order.
    #[serde(default)]
    pub priority: i64,
    /// Its altitude band [lower, upper], m; omitted is every altitude.
    /// Aircraft whose bands do not overlap are not deconflicted.
    #[serde(default)]
    pub altitude: Option<[f64; 2]>,
    /// Its own objective; omitted is the fleet's.
    #[serde(default)]
    pub objective: Option<Objective>,
    /// Its own flight limits (a slower or faster aircraft); omitted is the
    /// fleet's. Every aircraft's `segment_time` must be the fleet's.
    #[serde(default)]
    pub limits: Option<Limits>,
    /// Its entry of the previous fleet answer, as returned: the warm start,
    /// and the commitment it flies on if no new plan is found.
    #[serde(default)]
    pub previous: Option<PreviousDoc>,
}

/// What a fleet window reads back from an aircraft's previous answer.
#[derive(Debug, Clone, Deserialize)]
pub struct PreviousDoc {
    /// Its committed segments up to the backup; the first was flown since.
    pub segments: Vec<SegmentDoc>,
    /// Its backup, ending in `backup_lap` segments of a closed lap.
    #[serde(default)]
    pub backup: Vec<SegmentDoc>,
    /// Segments in the backup's closed lap.
    #[serde(default)]
    pub backup_lap: usize,
    /// Its plan after the first segment, past where the backup branches.
    #[serde(default)]
    pub look_ahead: Vec<SegmentDoc>,
    /// Its last segment is shorter than ℓ_min (an arrival's fallback).
    #[serde(default)]
    pub short_last_segment: bool,
}

/// What became of an aircraft in a fleet window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MemberOutcome {
    /// A new plan, with its backup.
    Planned,
    /// No new plan: it flies on along its previous commitment, which still
    /// verifies.
    FlewOn,
    /// No plan and no commitment yet: it has not departed.
    Waiting,
    /// No new plan, and its commitment no longer verifies.
    NoSafePlan,
}

/// One aircraft's answer in a fleet window. Send it back as `previous`.
#[derive(Debug, Clone, Serialize)]
pub struct WindowMemberAnswerDoc {
    /// The request's `id`.
    pub id: String,
    /// What became of it.
    pub status: MemberOutcome,
    /// Why its window found no new plan, when it did not.
    pub reason: Option<String>,
    /// What it is committed to, up to where the backup branches off; fly the
    /// first, then plan again. Empty when waiting or without a safe plan.
    pub segments: Vec<SegmentDoc>,
    /// Its backup after `segments`; empty when they reach the goal.
    pub backup: Vec<SegmentDoc>,
    /// Segments in the backup's closed lap (flying them again repeats them).
    pub backup_lap: usize,
    /// Its plan after the first segment, also past where the backup
    /// branches off (the next window's warm start).
    pub look_ahead: Vec<SegmentDoc>,
    /// The last segment is shorter than ℓ_min (an arrival's fallback).
    pub short_last_segment: bool,
    /// Its commitment ends at its goal.
    pub reached_goal: bool,
    /// Its place in the planning order, from 0.
    pub order: usize,
    /// Other aircraft it was deconflicted from.
    pub traffic: usize,
    /// Its window's wall-clock time, ms.
    pub wall_time_ms: f64,
    /// Anything its window did other than asked.
    pub warnings: Vec<String>,
}

/// The answer to a fleet window.
#[derive(Debug, Clone, Serialize)]
pub struct FleetWindowAnswerDoc {
    /// Per aircraft, in the request's order.
    pub aircraft: Vec<WindowMemberAnswerDoc>,
    /// The separation kept, m.
    pub separation: f64,
    /// Wall-clock time of the whole fleet window, ms.
    pub wall_time_ms: f64,
}

/// The fleet fields of a document, and the rest as the single document.
struct Split {
    aircraft: Value,
    separation: f64,
    rest: Value,
}

/// Takes the fleet's own fields out of `doc`, refusing one aircraft's
/// fields at the top level.
fn split(mut doc: Value, per_aircraft: &[&str]) -> Result<Split, PlanError> {
    let Value::Object(map) = &mut doc else {
        return Err(invalid("body", "must be an object"));
    };
    for key in per_aircraft {
        if map.contains_key(*key) {
            return Err(invalid(
                *key,
                "belongs to one aircraft: give it in each entry of `aircraft`",
            ));
        }
    }
    let aircraft = map
        .remove("aircraft")
        .ok_or_else(|| invalid("aircraft", "is required: the list of aircraft"))?;
    let separation = match map.remove("separation") {
        None | Some(Value::Null) => DEFAULT_SEPARATION,
        Some(v) => v
            .as_f64()
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(|| invalid("separation", format!("must be a number > 0, got {v}")))?,
    };
    if let Some(model) = map.remove("aircraft_model") {
        map.insert("aircraft".into(), model);
    }
    Ok(Split {
        aircraft,
        separation,
        rest: doc,
    })
}

/// The aircraft list as entries of type `T`, its length bounded.
fn members<T: for<'de> Deserialize<'de>>(list: Value) -> Result<Vec<T>, PlanError> {
    let Value::Array(items) = list else {
        return Err(invalid("aircraft", "must be a list"));
    };
    if items.is_empty() || items.len() > MAX_FLEET {
        return Err(invalid(
            "aircraft",
            format!("must hold 1 to {MAX_FLEET} aircraft, got {}", items.len()),
        ));
    }
    let mut wrapped = Map::new();
    wrapped.insert("aircraft".into(), Value::Array(items));
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct List<T> {
        aircraft: Vec<T>,
    }
    let list: List<T> = parse_value(Value::Object(wrapped))?;
    Ok(list.aircraft)
}

fn unique_ids<'a>(ids: impl Iterator<Item = &'a str>) -> Result<(), PlanError> {
    let mut seen = std::collections::HashSet::new();
    for (i, id) in ids.enumerate() {
        if !seen.insert(id) {
            return Err(invalid(
                format!("aircraft[{i}].id"),
                format!("\"{id}\" is used by an earlier aircraft; ids must be unique"),
            ));
        }
    }
    Ok(())
}

fn v(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn segments(list: &[SegmentDoc], dt: f64) -> Vec<Segment> {
    list.iter()
        .map(|s| Segment {
            duration: dt,
            ..s.to_segment()
        })
        .collect()
}

/// The commitment an aircraft's previous answer describes, refusing one
/// whose lap is longer than its backup.
fn previous(i: usize, p: &PreviousDoc, dt: f64) -> Result<Committed, PlanError> {
    let finite = |list: &[SegmentDoc]| {
        list.iter().all(|s| {
            s.control_points.iter().flatten().all(|x| x.is_finite()) && s.start_time.is_finite()
        })
    };
    let field = |f: &str| format!("aircraft[{i}].previous.{f}");
    if p.segments.is_empty() {
        return Err(invalid(
            field("segments"),
            "must hold at least the segment flown since",
        ));
    }
    for (name, list) in [
        ("segments", &p.segments),
        ("backup", &p.backup),
        ("look_ahead", &p.look_ahead),
    ] {
        if !finite(list) {
            return Err(invalid(field(name), "must be finite numbers"));
        }
    }
    if p.backup_lap > p.backup.len() {
        return Err(invalid(
            field("backup_lap"),
            format!(
                "is {} but the backup has {} segments",
                p.backup_lap,
                p.backup.len()
            ),
        ));
    }
    let plan = segments(&p.segments, dt);
    let backup = (!p.backup.is_empty()).then(|| Backup {
        follows: plan.len(),
        segments: segments(&p.backup, dt),
        lap_start: p.backup.len() - p.backup_lap,
        lap_len: p.backup_lap,
    });
    let mut c = Committed::from_parts(&plan, &[], backup.as_ref(), p.short_last_segment);
    c.look_ahead = segments(&p.look_ahead, dt);
    Ok(c)
}

/// Plans one fleet window from its document.
pub fn run_fleet_window(
    doc: Value,
    guides: &GuideCache,
) -> Result<FleetWindowAnswerDoc, PlanError> {
    let began = Instant::now();
    let split = split(
        doc,
        &["state", "goal", "warm_start", "warm_start_backup", "backup"],
    )?;
    let shared: WindowRequestDoc = parse_value(split.rest)?;
    let entries: Vec<WindowMemberDoc> = members(split.aircraft)?;
    unique_ids(entries.iter().map(|e| e.id.as_str()))?;
    let base = crate::api::window_config(&WindowRequestDoc {
        backup: true,
        ..shared.clone()
    });
    let dt = base.limits.segment_time;
    let members: Vec<Member> = entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            Ok(Member {
                state: State {
                    position: v(e.state.position),
                    velocity: e.state.velocity.map(v),
                    time: e.state.time,
                },
                route: None,
                goal: v(e.goal),
                priority: e.priority,
                altitude: e.altitude,
                config: PlannerConfig {
                    objective: e.objective.unwrap_or(base.objective),
                    limits: e.limits.unwrap_or(base.limits),
                    ..base
                },
                previous: e
                    .previous
                    .as_ref()
                    .map(|p| previous(i, p, dt))
                    .transpose()?,
                holding: false,
            })
        })
        .collect::<Result<_, PlanError>>()?;
    let field = Scenario {
        static_obstacles: shared.static_obstacles.clone(),
        dynamic_obstacles: shared.dynamic_obstacles.clone(),
        trajectory_obstacles: shared.trajectory_obstacles.clone(),
        no_fly_zones: shared.no_fly_zones.clone(),
        limits: shared.limits,
        ..Scenario::default()
    }
    .field();
    let steps = plan_fleet_window(&FleetWindow {
        members: &members,
        field: &field,
        separation: split.separation,
        guides: &[],
        guide_cache: Some(guides),
        deadline: crate::api::deadline(shared.time_budget_ms)?,
        fails: &|_| false,
    })?;
    Ok(FleetWindowAnswerDoc {
        aircraft: steps
            .iter()
            .zip(&entries)
            .map(|(s, e)| member_answer(e.id.clone(), s, v(e.goal)))
            .collect(),
        separation: split.separation,
        wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
    })
}

fn member_answer(id: String, s: &MemberStep, goal: Vec2) -> WindowMemberAnswerDoc {
    let docs = |list: &[Segment]| {
        list.iter()
            .map(SegmentDoc::from_segment)
            .collect::<Vec<_>>()
    };
    let (status, warnings) = match &s.outcome {
        Outcome::Planned(plan) => (MemberOutcome::Planned, plan.warnings.clone()),
        Outcome::FlewOn => (MemberOutcome::FlewOn, Vec::new()),
        Outcome::Waiting => (MemberOutcome::Waiting, Vec::new()),
        Outcome::NoSafePlan => (MemberOutcome::NoSafePlan, Vec::new()),
    };
    let (segments, backup, lap, look_ahead, short_last, reached) = match &s.commitment {
        Some(c) => {
            // The segment to fly next is always in `segments`, also once
            // flying on has reached the backup.
            let (plan, backup) = c
                .chain()
                .split_at(c.backup_from().clamp(1, c.chain().len()));
            let reached = c.lap_len() == 0
                && c.chain()
                    .last()
                    .is_some_and(|l| (l.curve.p[2] - goal).norm() < 1e-9);
            (
                docs(plan),
                docs(backup),
                c.lap_len(),
                docs(c.plan_rest()),
                c.short_last(),
                reached,
            )
        }
        None => (Vec::new(), Vec::new(), 0, Vec::new(), false, false),
    };
    WindowMemberAnswerDoc {
        id,
        status,
        reason: s.error.as_ref().map(|e| e.to_string()),
        segments,
        backup,
        backup_lap: lap,
        look_ahead,
        short_last_segment: short_last,
        reached_goal: reached,
        order: s.order,
        traffic: s.traffic,
        wall_time_ms: s.wall_time_ms,
        warnings,
    }
}

/// One aircraft of a fleet mission.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionMemberDoc {
    /// The caller's name for it; unique in the fleet.
    pub id: String,
    /// Where it starts [x, y], m, at mission time 0.
    pub start: [f64; 2],
    /// Where it must end [x, y], m.
    pub goal: [f64; 2],
    /// Its velocity at the start; omitted leaves heading and speed free.
    #[serde(default)]
    pub start_velocity: Option<[f64; 2]>,
    /// Higher is planned first.
    #[serde(default)]
    pub priority: i64,
    /// Its altitude band [lower, upper], m; omitted is every altitude.
    #[serde(default)]
    pub altitude: Option<[f64; 2]>,
    /// Its own objective; omitted is the fleet's.
    #[serde(default)]
    pub objective: Option<Objective>,
    /// Its own flight limits; omitted is the fleet's. Every aircraft's
    /// `segment_time` must be the fleet's.
    #[serde(default)]
    pub limits: Option<Limits>,
    /// Via points it passes in order before its goal (see `waypoint`).
    #[serde(default)]
    pub waypoints: Vec<crate::scenario::WaypointDoc>,
}

/// One aircraft's part of a fleet mission's answer.
#[derive(Debug, Clone, Serialize)]
pub struct MissionMemberAnswerDoc {
    /// The document's `id`.
    pub id: String,
    /// How it ended.
    pub status: MemberStatus,
    /// Why, when not at its goal.
    pub reason: Option<String>,
    /// What it flew, in order.
    pub segments: Vec<SegmentDoc>,
    /// What it is left committed to (its backup, `backup_lap` segments of
    /// it a closed lap); empty once it arrived.
    pub backup: Vec<SegmentDoc>,
    /// Segments of the closed lap that ends `backup`.
    pub backup_lap: usize,
    /// Exact measures of `segments` against the shared obstacles.
    pub metrics: MetricsDoc,
    /// Steps it planned afresh.
    pub planned: usize,
    /// Steps it flew on along its commitment.
    pub flew_on: usize,
    /// Steps it waited to depart.
    pub waited: usize,
    /// Each of its waypoints passed, in order.
    pub waypoints_passed: Vec<crate::waypoint::WaypointPass>,
}

/// The closest two aircraft came.
#[derive(Debug, Clone, Serialize)]
pub struct ClosestDoc {
    /// Their ids.
    pub pair: [String; 2],
    /// Their distance, m.
    pub distance: f64,
    /// When, mission time, s.
    pub time: f64,
}

/// One fleet step, as the mission's answer lists them.
#[derive(Debug, Clone, Serialize)]
pub struct FleetStepDoc {
    /// Step number, from 0.
    pub index: usize,
    /// Mission time, s.
    pub time: f64,
    /// Aircraft flying or waiting.
    pub active: usize,
    /// Those that planned afresh.
    pub planned: usize,
    /// Those that flew on along their commitment.
    pub flew_on: usize,
    /// Those waiting to depart.
    pub waiting: usize,
    /// Those left without a safe plan.
    pub no_safe_plan: usize,
    /// Wall-clock time of the fleet window, ms.
    pub wall_time_ms: f64,
}

/// The answer to a fleet mission.
#[derive(Debug, Clone, Serialize)]
pub struct FleetMissionAnswerDoc {
    /// The document's `name`, if any.
    pub name: Option<String>,
    /// Per aircraft, in the document's order.
    pub aircraft: Vec<MissionMemberAnswerDoc>,
    /// The separation kept, m.
    pub separation: f64,
    /// The least distance between any two aircraft whose altitude bands
    /// overlap, over what they flew and are left committed to, m; null
    /// with fewer than two aloft together.
    pub min_separation: Option<f64>,
    /// Which pair, and when.
    pub closest: Option<ClosestDoc>,
    /// Every fleet step.
    pub steps: Vec<FleetStepDoc>,
    /// Wall-clock time of the whole mission, ms.
    pub wall_time_ms: f64,
}

/// The fleet mission a document describes, with the members' ids.
pub fn fleet_mission(doc: Value) -> Result<(FleetMission, Vec<String>, Option<String>), PlanError> {
    let split = split(doc, &["start", "goal", "start_velocity", "backup"])?;
    let shared: Scenario = parse_value(split.rest)?;
    if !shared.waypoints.is_empty() {
        return Err(invalid(
            "waypoints",
            "a fleet shares no route: give each aircraft its own waypoints",
        ));
    }
    let entries: Vec<MissionMemberDoc> = members(split.aircraft)?;
    unique_ids(entries.iter().map(|e| e.id.as_str()))?;
    let base = PlannerConfig {
        backup: true,
        ..shared.config()
    };
    let aircraft = entries
        .iter()
        .map(|e| FleetAircraft {
            start: v(e.start),
            start_velocity: e.start_velocity.map(v),
            goal: v(e.goal),
            priority: e.priority,
            altitude: e.altitude,
            config: PlannerConfig {
                objective: e.objective.unwrap_or(base.objective),
                limits: e.limits.unwrap_or(base.limits),
                ..base
            },
            waypoints: e.waypoints.iter().map(|w| w.waypoint()).collect(),
        })
        .collect();
    let mission = FleetMission {
        aircraft,
        field: shared.field(),
        separation: split.separation,
        max_steps: shared.max_steps,
    };
    validate_mission(&mission, &entries)?;
    Ok((
        mission,
        entries.into_iter().map(|e| e.id).collect(),
        shared.name,
    ))
}

/// Refuses starts and goals inside a static obstacle, or starts closer than
/// the separation, naming the aircraft.
fn validate_mission(m: &FleetMission, entries: &[MissionMemberDoc]) -> Result<(), PlanError> {
    for (i, a) in m.aircraft.iter().enumerate() {
        let alone = crate::mission::Mission {
            start: a.start,
            goal: a.goal,
            start_velocity: a.start_velocity,
            field: m.field.clone(),
            config: a.config,
            max_steps: m.max_steps,
            waypoints: a.waypoints.clone(),
        };
        alone
            .validate()
            .map_err(|e| super::rename(e, &format!("aircraft[{i}]")))?;
        for (j, b) in m.aircraft.iter().enumerate().take(i) {
            let close = (a.start - b.start).norm() < m.separation;
            if close && super::bands_overlap(a.altitude, b.altitude) {
                return Err(invalid(
                    format!("aircraft[{i}].start"),
                    format!(
                        "is {:.3} m from aircraft[{j}] (\"{}\")'s start, closer than the separation {} m",
                        (a.start - b.start).norm(),
                        entries[j].id,
                        m.separation
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Runs a fleet mission from its document.
pub fn run_fleet_mission(
    doc: Value,
    time_budget_ms: Option<f64>,
) -> Result<FleetMissionAnswerDoc, PlanError> {
    let (mission, ids, name) = fleet_mission(doc)?;
    let deadline = crate::api::deadline(time_budget_ms)?;
    let result = super::plan_fleet_mission(&mission, deadline, &|_, _| false)?;
    Ok(mission_answer(&result, &ids, name, mission.separation))
}

/// A fleet mission's answer document.
pub fn mission_answer(
    r: &FleetMissionResult,
    ids: &[String],
    name: Option<String>,
    separation: f64,
) -> FleetMissionAnswerDoc {
    let docs = |list: &[Segment]| {
        list.iter()
            .map(SegmentDoc::from_segment)
            .collect::<Vec<_>>()
    };
    FleetMissionAnswerDoc {
        name,
        aircraft: r
            .members
            .iter()
            .zip(ids)
            .map(|(m, id)| MissionMemberAnswerDoc {
                id: id.clone(),
                status: m.status,
                reason: m.reason.clone(),
                segments: docs(&m.segments),
                backup: docs(&m.backup),
                backup_lap: m.backup_lap,
                metrics: MetricsDoc::from_metrics(&m.metrics),
                planned: m.planned,
                flew_on: m.flew_on,
                waited: m.waited,
                waypoints_passed: m.waypoints_passed.clone(),
            })
            .collect(),
        separation,
        min_separation: r.closest.map(|c| c.distance),
        closest: r.closest.map(|c| ClosestDoc {
            pair: [ids[c.pair.0].clone(), ids[c.pair.1].clone()],
            distance: c.distance,
            time: c.time,
        }),
        steps: r
            .steps
            .iter()
            .map(|s| FleetStepDoc {
                index: s.index,
                time: s.time,
                active: s.active,
                planned: s.planned,
                flew_on: s.flew_on,
                waiting: s.waiting,
                no_safe_plan: s.no_safe_plan,
                wall_time_ms: s.wall_time_ms,
            })
            .collect(),
        wall_time_ms: r.wall_time_ms,
    }
}
