//! A fleet mission: N receding-horizon missions flown together, one fleet
//! window per step, each aircraft flying the first segment of what it is
//! committed to after that window.

use super::route::FleetRoute;
use super::RouteLeg;
use super::{plan_fleet_window, FleetWindow, Member, Outcome};
use crate::bezier::Vec2;
use crate::guidance::GuideCache;
use crate::guidance::GuideMap;
use crate::horizon::{PlannerConfig, Segment, State};
use crate::keepout::Flight;
use crate::mission::{Committed, Mission, MissionMetrics, Route, StuckDetector, StuckSettings};
use crate::obstacles::ObstacleField;
use crate::waypoint::{route_length, Waypoint, WaypointPass};
use crate::PlanError;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// One aircraft of a fleet mission.
#[derive(Debug, Clone)]
pub struct FleetAircraft {
    /// Where it starts, m, at mission time 0.
    pub start: Vec2,
    /// Its velocity at the start; `None` leaves heading and speed free.
    pub start_velocity: Option<Vec2>,
    /// Where it must end, m.
    pub goal: Vec2,
    /// Higher is planned first.
    pub priority: i64,
    /// Its altitude band [lower, upper], m; `None` is every altitude.
    pub altitude: Option<[f64; 2]>,
    /// How its windows plan.
    pub config: PlannerConfig,
    /// Via points it passes in order before its goal (see `waypoint`).
    pub waypoints: Vec<Waypoint>,
}

impl FleetAircraft {
    /// The points it passes in order after its start: each waypoint, then
    /// its goal.
    fn route_point(&self, k: usize) -> Option<Vec2> {
        match k.cmp(&self.waypoints.len()) {
            std::cmp::Ordering::Less => Some(self.waypoints[k].position),
            std::cmp::Ordering::Equal => Some(self.goal),
            std::cmp::Ordering::Greater => None,
        }
    }
}

/// What re-routing an aircraft onto its next leg needs.
struct RouteContext<'a> {
    field: &'a ObstacleField,
    guides: &'a GuideCache,
    deadline: Option<Instant>,
}

/// A fleet mission's inputs.
#[derive(Debug, Clone)]
pub struct FleetMission {
    /// The aircraft, in the order their results are given.
    pub aircraft: Vec<FleetAircraft>,
    /// The obstacles they share.
    pub field: ObstacleField,
    /// The least distance between any two aircraft, m.
    pub separation: f64,
    /// Steps before the mission gives up; `None` picks a bound from the
    /// longest straight-line distance.
    pub max_steps: Option<usize>,
}

/// How one aircraft's part of a fleet mission ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MemberStatus {
    /// Its last segment ends exactly at its goal.
    ReachedGoal,
    /// The step budget ran out while it flew its verified holding pattern.
    Holding,
    /// A window found no plan and its commitment no longer verified.
    NoSafePlan,
    /// It never found a first plan: it did not depart.
    NotDeparted,
    /// The step budget ran out before its goal, while not holding.
    StepBudgetExhausted,
    /// The caller's time budget ran out.
    Deadline,
}

/// One aircraft's result.
#[derive(Debug, Clone)]
pub struct MemberResult {
    /// How it ended.
    pub status: MemberStatus,
    /// Why, when not at its goal.
    pub reason: Option<String>,
    /// The segments it flew, in order.
    pub segments: Vec<Segment>,
    /// What it is left committed to after its last flown segment (its
    /// backup, laps repeating); empty once it arrived or without one.
    pub backup: Vec<Segment>,
    /// Segments at the end of `backup` that form its closed lap.
    pub backup_lap: usize,
    /// Exact measures of what it flew, against the shared obstacles.
    pub metrics: MissionMetrics,
    /// Steps it planned afresh, flew on, or waited to depart.
    pub planned: usize,
    /// Steps it flew on along its commitment.
    pub flew_on: usize,
    /// Steps it waited to depart.
    pub waited: usize,
    /// Each of its waypoints passed, in order.
    pub waypoints_passed: Vec<WaypointPass>,
}

/// One fleet step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Step number, from 0.
    pub index: usize,
    /// Mission time of the step, s.
    pub time: f64,
    /// Aircraft still flying (or waiting) at the step.
    pub active: usize,
    /// Of them, those that planned afresh.
    pub planned: usize,
    /// Those that flew on along their commitment.
    pub flew_on: usize,
    /// Those waiting to depart.
    pub waiting: usize,
    /// Those left without a safe plan.
    pub no_safe_plan: usize,
    /// Wall-clock time of the whole fleet window, ms.
    pub wall_time_ms: f64,
}

/// The closest two aircraft came, over everything they flew and are left
/// committed to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// The pair, by index.
    pub pair: (usize, usize),
    /// Their distance, m.
    pub distance: f64,
    /// When, mission time, s.
    pub time: f64,
}

/// A fleet mission's result.
#[derive(Debug, Clone)]
pub struct FleetMissionResult {
    /// Per aircraft, in the order given.
    pub members: Vec<MemberResult>,
    /// Per step.
    pub steps: Vec<StepReport>,
    /// The closest approach of any pair whose altitude bands overlap;
    /// `None` with fewer than two such aircraft aloft together.
    pub closest: Option<Closest>,
    /// Wall-clock time of the whole mission, ms.
    pub wall_time_ms: f64,
}

/// One aircraft in flight. Like a single mission (`MissionRun`), it gives
/// up a corridor it cannot get through (`route`), and when it stops making
/// progress for good it holds, and stays traffic.
struct Flying {
    state: State,
    previous: Option<Committed>,
    flown: Vec<Segment>,
    route: FleetRoute,
    stuck: StuckDetector,
    /// Why it gave up making progress, once it did: it then flies on along
    /// its holding pattern without planning.
    holding: Option<String>,
    ended: Option<(MemberStatus, Option<String>)>,
    planned: usize,
    flew_on: usize,
    waited: usize,
    /// Its waypoints passed so far, and where.
    passes: Vec<WaypointPass>,
}

impl Flying {
    fn new(
        a: &FleetAircraft,
        field: &ObstacleField,
        guides: &GuideCache,
        deadline: Option<Instant>,
    ) -> Self {
        let config = &a.config;
        Flying {
            state: State {
                position: a.start,
                velocity: a.start_velocity,
                time: 0.0,
            },
            previous: None,
            flown: Vec::new(),
            route: FleetRoute::new(
                a.route_point(0).unwrap_or(a.goal),
                config.guidance,
                field,
                config.safety_margin,
                guides,
                deadline,
            ),
            stuck: StuckDetector::new(StuckSettings::for_config(config)),
            holding: None,
            ended: None,
            planned: 0,
            flew_on: 0,
            waited: 0,
            passes: Vec::new(),
        }
    }

    /// Its goal this step and its place on its route: the next waypoint,
    /// passed on the way to the point after it once within reach (as a
    /// single mission's), or its own goal once every waypoint is passed.
    fn target(&self, a: &FleetAircraft) -> (Vec2, Option<RouteLeg>) {
        let k = self.passes.len();
        let Some(w) = a.waypoints.get(k).copied() else {
            return (a.goal, None);
        };
        let near = w.within_reach(&a.config, self.route.distance_to_go(self.state.position));
        let next = a.route_point(k + 1).unwrap_or(a.goal);
        let pass = near.then_some((w, next, k + 1 < a.waypoints.len()));
        (w.position, Some(RouteLeg { pass }))
    }

    /// Records the waypoints `segment` passes; on each, the route leads to
    /// the next point and progress is judged afresh.
    fn pass_waypoints(&mut self, a: &FleetAircraft, segment: &Segment, cx: &RouteContext) {
        while let Some(pass) = a
            .waypoints
            .get(self.passes.len())
            .and_then(|w| w.passed_by(segment, self.passes.len()))
        {
            self.passes.push(pass);
            let goal = a.route_point(self.passes.len()).unwrap_or(a.goal);
            self.route = FleetRoute::new(
                goal,
                a.config.guidance,
                cx.field,
                a.config.safety_margin,
                cx.guides,
                cx.deadline,
            );
            self.stuck
                .new_leg(self.route.distance_to_go(segment.curve.p[2]));
        }
    }

    /// Flies the first segment of `c`, passing the waypoints it reaches;
    /// it arrives when that segment ends at its goal with every waypoint
    /// passed. Then judges its progress.
    fn fly_on_route(&mut self, c: Committed, a: &FleetAircraft, cx: &RouteContext) {
        let segment = c.chain()[0];
        let at_goal = self.fly(c, a.goal);
        self.pass_waypoints(a, &segment, cx);
        if at_goal && self.route_done(a) {
            self.ended = Some((MemberStatus::ReachedGoal, None));
        }
        self.judge_progress();
    }

    /// Every waypoint is passed: arriving at the goal ends its flight.
    fn route_done(&self, a: &FleetAircraft) -> bool {
        self.passes.len() == a.waypoints.len()
    }

    /// Still flying (or waiting to depart), and still trying to get there.
    fn trying(&self) -> bool {
        self.ended.is_none() && self.holding.is_none()
    }

    /// Judges progress after a segment flown.
    fn judge_progress(&mut self) {
        if self.holding.is_none() {
            self.holding = self
                .stuck
                .after_segment(&mut self.route, self.state.position);
        }
    }

    /// Flies the first segment of `c`, now its commitment; whether that
    /// segment ends the flight at `goal`.
    fn fly(&mut self, c: Committed, goal: Vec2) -> bool {
        let segment = c.chain()[0];
        let last = c.chain().len() == 1 && c.lap_len() == 0;
        self.flown.push(segment);
        self.state = State {
            position: segment.curve.p[2],
            velocity: Some(segment.end_velocity()),
            time: segment.end_time(),
        };
        self.previous = Some(c);
        last && (segment.curve.p[2] - goal).norm() < 1e-9
    }

    /// Waits at the start for one step.
    fn wait(&mut self, dt: f64) {
        self.state.time += dt;
        self.waited += 1;
    }
}

/// Flies the fleet from the starts to the goals, one fleet window per step;
/// `fails(step, aircraft)` makes that aircraft's window fail (fault
/// injection). The invariant of `fleet` holds at every step.
pub fn plan_fleet_mission(
    mission: &FleetMission,
    deadline: Option<Instant>,
    fails: &dyn Fn(usize, usize) -> bool,
) -> Result<FleetMissionResult, PlanError> {
    let began = Instant::now();
    let n = mission.aircraft.len();
    let alone: Vec<Mission> = mission
        .aircraft
        .iter()
        .map(|a| alone(a, &mission.field))
        .collect();
    let guides = GuideCache::new(n.max(16), 5_000);
    let mut flying: Vec<Flying> = mission
        .aircraft
        .iter()
        .map(|a| Flying::new(a, &mission.field, &guides, deadline))
        .collect();
    let mut steps = Vec::new();
    for index in 0..step_budget(mission) {
        if !flying.iter().any(Flying::trying) {
            break;
        }
        if deadline.is_some_and(|d| Instant::now() >= d) {
            for f in flying.iter_mut().filter(|f| f.ended.is_none()) {
                f.ended = Some((
                    MemberStatus::Deadline,
                    Some("the time budget ran out".into()),
                ));
            }
            break;
        }
        let report = fleet_step(mission, &mut flying, index, &guides, deadline, fails)?;
        steps.push(report);
    }
    for f in flying.iter_mut().filter(|f| f.ended.is_none()) {
        let holding = f.previous.as_ref().is_some_and(|p| p.holding());
        f.ended = Some(match (&f.previous, holding) {
            (None, _) => (
                MemberStatus::NotDeparted,
                Some("no first plan was found".into()),
            ),
            (Some(_), _) if f.holding.is_some() => (MemberStatus::Holding, f.holding.clone()),
            (Some(_), true) => (
                MemberStatus::Holding,
                Some("the step budget ran out while it held".into()),
            ),
            (Some(_), false) => (
                MemberStatus::StepBudgetExhausted,
                Some("the step budget ran out".into()),
            ),
        });
    }
    Ok(finish(mission, &alone, flying, steps, began))
}

/// Steps before a fleet mission gives up: as for one mission, from the
/// longest straight-line distance, with room for waiting to depart.
fn step_budget(mission: &FleetMission) -> usize {
    mission.max_steps.unwrap_or_else(|| {
        let longest = mission
            .aircraft
            .iter()
            .map(|a| {
                let route = (0..=a.waypoints.len()).filter_map(|k| a.route_point(k));
                route_length(a.start, route) / a.config.limits.min_length
            })
            .fold(0.0, f64::max);
        (4.0 * longest).ceil() as usize + 40 + mission.aircraft.len()
    })
}

/// One fleet window over the aircraft still flying, and one segment flown
/// by each.
fn fleet_step(
    mission: &FleetMission,
    flying: &mut [Flying],
    index: usize,
    guides: &GuideCache,
    deadline: Option<Instant>,
    fails: &dyn Fn(usize, usize) -> bool,
) -> Result<StepReport, PlanError> {
    let began = Instant::now();
    let active: Vec<usize> = (0..flying.len())
        .filter(|&i| flying[i].ended.is_none())
        .collect();
    let members: Vec<Member> = active
        .iter()
        .map(|&i| {
            let a = &mission.aircraft[i];
            let (goal, route) = flying[i].target(a);
            Member {
                state: flying[i].state,
                goal,
                route,
                priority: a.priority,
                altitude: a.altitude,
                config: a.config,
                previous: flying[i].previous.clone(),
                holding: flying[i].holding.is_some(),
            }
        })
        .collect();
    let own_guides: Vec<Option<&GuideMap>> =
        active.iter().map(|&i| flying[i].route.own()).collect();
    let window_fails = |k: usize| fails(index, active[k]);
    let results = plan_fleet_window(&FleetWindow {
        members: &members,
        field: &mission.field,
        separation: mission.separation,
        guides: &own_guides,
        guide_cache: Some(guides),
        deadline,
        fails: &window_fails,
    })?;
    let time = members.first().map_or(0.0, |m| m.state.time);
    let mut report = StepReport {
        index,
        time,
        active: active.len(),
        planned: 0,
        flew_on: 0,
        waiting: 0,
        no_safe_plan: 0,
        wall_time_ms: 0.0,
    };
    let cx = RouteContext {
        field: &mission.field,
        guides,
        deadline,
    };
    for (k, step) in results.into_iter().enumerate() {
        let i = active[k];
        let f = &mut flying[i];
        let a = &mission.aircraft[i];
        let dt = a.config.limits.segment_time;
        match (step.outcome, step.commitment) {
            (Outcome::Planned(_), Some(c)) => {
                report.planned += 1;
                f.planned += 1;
                f.fly_on_route(c, a, &cx);
            }
            (Outcome::FlewOn, Some(c)) => {
                report.flew_on += 1;
                f.flew_on += 1;
                f.fly_on_route(c, a, &cx);
            }
            (Outcome::Waiting, _)
                if waiting_is_futile(
                    step.error.as_ref(),
                    step.traffic,
                    &mission.field,
                    window_fails(k),
                ) =>
            {
                report.no_safe_plan += 1;
                let why = step.error.map(|e| e.to_string()).unwrap_or_default();
                f.ended = Some((
                    MemberStatus::NoSafePlan,
                    Some(format!(
                        "step {index} at t = {time:.1} s: cannot depart: {why} (nothing in its \
                         field moves and no aircraft is in its way, so waiting cannot help)"
                    )),
                ));
            }
            (Outcome::Waiting, _) => {
                report.waiting += 1;
                f.wait(dt);
            }
            (_, _) => {
                report.no_safe_plan += 1;
                // Its commitment no longer verifies: it is nobody's traffic.
                f.previous = None;
                let why = step.error.map(|e| e.to_string()).unwrap_or_default();
                f.ended = Some((
                    MemberStatus::NoSafePlan,
                    Some(format!("step {index} at t = {time:.1} s: {why}")),
                ));
            }
        }
    }
    report.wall_time_ms = began.elapsed().as_secs_f64() * 1e3;
    Ok(report)
}

/// An aircraft on the ground waits for its sky to change. It cannot when its
/// window was refused as infeasible (not cut short by the clock or by an
/// injected failure) with no other aircraft in its way and nothing in the
/// field that moves: the same window then comes at every step, only later,
/// and would be refused again until the mission's budget ran out.
fn waiting_is_futile(
    error: Option<&PlanError>,
    traffic: usize,
    field: &ObstacleField,
    injected: bool,
) -> bool {
    !injected
        && traffic == 0
        && matches!(error, Some(PlanError::Infeasible { .. }))
        && field.keepouts.is_empty()
        && field.obstacles.iter().all(|o| o.is_static())
}

/// What one aircraft flew and is left committed to, as a flight.
fn whole_flight(f: &Flying) -> Option<Flight> {
    let first = f.flown.first()?;
    let mut curves: Vec<_> = f.flown.iter().map(|s| s.curve).collect();
    let mut lap_len = 0;
    if let Some(p) = f.previous.as_ref().filter(|p| p.chain().len() > 1) {
        curves.extend(p.chain()[1..].iter().map(|s| s.curve));
        lap_len = p.lap_len();
    }
    Some(Flight {
        start_time: first.start_time,
        segment_time: first.duration,
        curves,
        lap_len,
    })
}

fn finish(
    mission: &FleetMission,
    alone: &[Mission],
    flying: Vec<Flying>,
    steps: Vec<StepReport>,
    began: Instant,
) -> FleetMissionResult {
    let flights: Vec<Option<Flight>> = flying.iter().map(whole_flight).collect();
    let mut closest: Option<Closest> = None;
    for a in 0..flights.len() {
        for b in a + 1..flights.len() {
            let bands =
                super::bands_overlap(mission.aircraft[a].altitude, mission.aircraft[b].altitude);
            let (Some(fa), Some(fb)) = (&flights[a], &flights[b]) else {
                continue;
            };
            if !bands {
                continue;
            }
            if let Some((distance, time)) = fa.closest_approach(fb) {
                if closest.is_none_or(|c| distance < c.distance) {
                    closest = Some(Closest {
                        pair: (a, b),
                        distance,
                        time,
                    });
                }
            }
        }
    }
    let members = flying
        .into_iter()
        .zip(alone)
        .map(|(f, a)| member_result(f, a))
        .collect();
    FleetMissionResult {
        members,
        steps,
        closest,
        wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
    }
}

/// Aircraft `a` as a mission of its own: what its map memory remembers and
/// its metrics are measured against.
fn alone(a: &FleetAircraft, field: &ObstacleField) -> Mission {
    Mission {
        start: a.start,
        goal: a.goal,
        start_velocity: a.start_velocity,
        field: field.clone(),
        config: a.config,
        max_steps: None,
        waypoints: a.waypoints.clone(),
    }
}

fn member_result(f: Flying, alone: &Mission) -> MemberResult {
    let (status, reason) = f
        .ended
        .clone()
        .unwrap_or((MemberStatus::StepBudgetExhausted, None));
    let (backup, backup_lap) = match (&f.previous, status) {
        (Some(p), s) if s != MemberStatus::ReachedGoal => (p.chain()[1..].to_vec(), p.lap_len()),
        _ => (Vec::new(), 0),
    };
    MemberResult {
        status,
        reason,
        metrics: alone.metrics(&f.flown),
        segments: f.flown,
        backup,
        backup_lap,
        planned: f.planned,
        flew_on: f.flew_on,
        waited: f.waited,
        waypoints_passed: f.passes,
    }
}
