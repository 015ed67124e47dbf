//! The receding-horizon mission (fly one segment, plan again) and the
//! full-knowledge optimisation of a whole mission at once.

use crate::bezier::{QuadBezier, Vec2};
use crate::check::{check_chain, Tolerance};
use crate::error::{invalid, require_finite_point};
use crate::guidance::{Circle, Guidance, GuideMap};
use crate::horizon::{
    plan_window_accounted, PlannerConfig, Segment, StartKind, State, WindowFailure, WindowPlan,
    WindowRequest,
};
use crate::objectives::{segment_energy, Objective};
use crate::obstacles::ObstacleField;
use crate::scp::{ScpSettings, ScpStats, Solver, WindowProblem};
use crate::PlanError;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// A whole mission: where from, where to, what is in the way, how to fly.
#[derive(Debug, Clone)]
pub struct Mission {
    pub start: Vec2,
    pub goal: Vec2,
    /// `None` leaves the initial heading and speed to the planner.
    pub start_velocity: Option<Vec2>,
    pub field: ObstacleField,
    pub config: PlannerConfig,
    /// Windows before the mission gives up; `None` picks a bound from the
    /// straight-line distance.
    pub max_steps: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionStatus {
    /// The last committed segment ends exactly at the goal.
    ReachedGoal,
    /// A window found no safe plan and no earlier plan was left to fly.
    NoFeasiblePlan,
    /// The distance to the goal stopped shrinking for many windows.
    Stuck,
    StepBudgetExhausted,
    /// The caller's time budget ran out.
    Deadline,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowOutcome {
    /// A fresh plan was found and its first segment flown.
    Planned,
    /// No fresh plan; the previous window's next segment, still clear of
    /// everything now in view, was flown instead.
    FlewPreviousPlan,
    Failed,
}

/// Per-window record of a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowReport {
    pub index: usize,
    pub time: f64,
    pub outcome: WindowOutcome,
    pub stats: ScpStats,
    pub starts_tried: usize,
    pub starts_feasible: usize,
    pub winning_start: Option<StartKind>,
    /// The plan flown reaches the goal or ends with room to hold.
    pub room_to_hold: Option<bool>,
    pub obstacles_in_view: usize,
    pub wall_time_ms: f64,
    pub reason: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MissionMetrics {
    pub length: f64,
    pub time: f64,
    pub energy: f64,
    /// Exact least clearance to every obstacle of the mission, m.
    pub min_clearance: f64,
    pub segments: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MissionResult {
    pub status: MissionStatus,
    pub reason: Option<String>,
    /// Corridors the stuck detector gave up (shortest-path guidance only).
    pub reroutes: usize,
    pub segments: Vec<Segment>,
    pub windows: Vec<WindowReport>,
    pub metrics: MissionMetrics,
    pub wall_time_ms: f64,
}

impl MissionResult {
    pub fn reached_goal(&self) -> bool {
        self.status == MissionStatus::ReachedGoal
    }
}

impl Mission {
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
        Ok(())
    }

    fn step_budget(&self) -> usize {
        self.max_steps.unwrap_or_else(|| {
            let d = (self.goal - self.start).norm();
            (4.0 * d / self.config.limits.min_length).ceil() as usize + 40
        })
    }

    /// Exact metrics of a flown chain against every obstacle of the mission.
    pub fn metrics(&self, segments: &[Segment]) -> MissionMetrics {
        let curves: Vec<QuadBezier> = segments.iter().map(|s| s.curve).collect();
        let inflated: Vec<_> = self
            .field
            .obstacles
            .iter()
            .map(|o| crate::Obstacle {
                radius: o.radius + self.config.safety_margin,
                ..*o
            })
            .collect();
        let verdict = check_chain(
            &curves,
            0.0,
            &self.config.limits,
            &inflated,
            true,
            &Tolerance::default(),
        );
        let dt = self.config.limits.segment_time;
        MissionMetrics {
            length: curves.iter().map(|c| c.arc_length()).sum(),
            time: segments.len() as f64 * dt,
            energy: curves
                .iter()
                .map(|c| segment_energy(&self.config.aircraft, c, dt))
                .sum(),
            min_clearance: verdict.min_clearance + self.config.safety_margin,
            segments: segments.len(),
        }
    }
}

/// The search effort of a window's failed attempts.
#[derive(Debug, Clone, Copy, Default)]
struct Effort {
    stats: ScpStats,
    starts_tried: usize,
    obstacles_in_view: usize,
}

impl Effort {
    fn add(&mut self, failure: &WindowFailure) {
        self.stats.absorb(&failure.stats);
        self.starts_tried += failure.starts_tried;
        self.obstacles_in_view = self.obstacles_in_view.max(failure.obstacles_in_view);
    }
}

fn report(
    index: usize,
    time: f64,
    outcome: WindowOutcome,
    plan: Option<&WindowPlan>,
    spent: &Effort,
    reason: Option<String>,
    wall: f64,
) -> WindowReport {
    let mut stats = spent.stats;
    if let Some(p) = plan {
        stats.absorb(&p.stats);
    }
    WindowReport {
        index,
        time,
        outcome,
        stats,
        starts_tried: spent.starts_tried + plan.map(|p| p.starts.len()).unwrap_or(0),
        starts_feasible: plan
            .map(|p| p.starts.iter().filter(|s| s.feasible).count())
            .unwrap_or(0),
        winning_start: plan.map(|p| p.winning_start),
        room_to_hold: plan.map(|p| p.room_to_hold),
        obstacles_in_view: plan.map_or(spent.obstacles_in_view, |p| p.obstacles_in_view),
        wall_time_ms: wall,
        reason,
    }
}

/// Re-routes a mission may make before a stall ends it.
const MAX_REROUTES: usize = 3;

/// What the aircraft has seen so far: every static obstacle that has come
/// into view, and the guide built around them (with shortest-path guidance).
/// The guide is rebuilt only when something new appears.
struct MapMemory<'m> {
    mission: &'m Mission,
    seen: Vec<bool>,
    /// Corridors given up by re-routing: circles in the guide only, never
    /// constraints on the path.
    excluded: Vec<Circle>,
    guide: Option<GuideMap>,
    /// The mission's deadline, which also bounds rebuilding the guide.
    deadline: Option<Instant>,
}

impl<'m> MapMemory<'m> {
    fn new(mission: &'m Mission, deadline: Option<Instant>) -> Self {
        MapMemory {
            mission,
            seen: vec![false; mission.field.len()],
            excluded: Vec::new(),
            guide: None,
            deadline,
        }
    }

    /// Distance to go: along the guide when there is one, else straight.
    fn distance_to_go(&self, x: Vec2) -> f64 {
        self.guide
            .as_ref()
            .and_then(|g| g.cost_to_go(x))
            .map_or((self.mission.goal - x).norm(), |t| t.distance_from(x))
    }

    /// Gives up the corridor the guide leads into from `x`: a circle on the
    /// guide's first leg, `reach` ahead at most, so the guide takes the
    /// next-best way round. False when there is nothing to give up (no
    /// guide, or the goal itself lies ahead).
    fn exclude_corridor(&mut self, x: Vec2, reach: f64) -> bool {
        let Some(to_go) = self.guide.as_ref().and_then(|g| g.cost_to_go(x)) else {
            return false;
        };
        let leg = to_go.waypoint - x;
        let ahead = leg.norm().min(reach);
        if ahead < 1.0 {
            return false;
        }
        let blocker = Circle {
            center: x + leg * (ahead / leg.norm()),
            radius: 0.5 * ahead,
        };
        if (self.mission.goal - blocker.center).norm() <= blocker.radius + 1.0 {
            return false;
        }
        self.excluded.push(blocker);
        self.rebuild();
        true
    }

    fn rebuild(&mut self) {
        let margin = self.mission.config.safety_margin;
        let remembered: Vec<Circle> = self
            .mission
            .field
            .obstacles
            .iter()
            .zip(&self.seen)
            .filter(|(_, seen)| **seen)
            .map(|(o, _)| Circle {
                center: o.center,
                radius: o.radius + margin,
            })
            .chain(self.excluded.iter().copied())
            .collect();
        // The map only grows, so the guide is extended by what is new rather
        // than built again. Out of time, the old guide stays: the mission
        // loop stops at its next deadline check anyway.
        let rebuilt = match &self.guide {
            Some(guide) => {
                let key = |c: &Circle| {
                    [
                        c.center.x.to_bits(),
                        c.center.y.to_bits(),
                        c.radius.to_bits(),
                    ]
                };
                let known: std::collections::HashSet<[u64; 3]> =
                    guide.circles().iter().map(key).collect();
                let added = remembered
                    .into_iter()
                    .filter(|c| !known.contains(&key(c)))
                    .collect();
                guide.extended(added, self.deadline)
            }
            None => GuideMap::build(self.mission.goal, remembered, self.deadline),
        };
        if let Some(guide) = rebuilt {
            self.guide = Some(guide);
        }
    }

    /// Takes in what is in view from `state`; true when the map grew (the
    /// guide's distances then jump up, which is not a lack of progress).
    fn observe(&mut self, state: &State) -> bool {
        let config = &self.mission.config;
        if config.guidance != Guidance::ShortestPath {
            return false;
        }
        let field = &self.mission.field;
        let view = field.in_view(
            state.position,
            state.time,
            config.segments_per_window as f64 * config.limits.segment_time,
            config.field_of_view(),
            0.0,
        );
        let mut grew = self.guide.is_none();
        for id in &view.ids {
            if let Some(k) = field.ids.iter().position(|x| x == id) {
                if field.obstacles[k].is_static() && !self.seen[k] {
                    self.seen[k] = true;
                    grew = true;
                }
            }
        }
        if grew {
            self.rebuild();
        }
        grew
    }
}

/// Flies the receding horizon from start to goal: each window sees only the
/// obstacles in its field of view, the first segment is committed, and the
/// loop ends at the goal or with a status that says why not.
pub fn plan_mission(
    mission: &Mission,
    deadline: Option<Instant>,
) -> Result<MissionResult, PlanError> {
    let began = Instant::now();
    mission.validate()?;
    let config = &mission.config;
    let dt = config.limits.segment_time;
    let mut state = State {
        position: mission.start,
        velocity: mission.start_velocity,
        time: 0.0,
    };
    let mut flown: Vec<Segment> = Vec::new();
    let mut windows = Vec::new();
    let mut previous: Option<Vec<Segment>> = None;
    let mut best_distance = f64::INFINITY;
    let mut since_progress = 0;
    let stall_limit = 12 + 4 * config.segments_per_window;
    let reroute_after = 2 * config.segments_per_window + 2;
    let reroute_reach = 0.5 * config.field_of_view();
    let mut reroutes = 0;
    let mut status = MissionStatus::StepBudgetExhausted;
    let mut reason = None;
    let mut memory = MapMemory::new(mission, deadline);
    for index in 0..mission.step_budget() {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            status = MissionStatus::Deadline;
            reason = Some("the time budget ran out before the goal was reached".into());
            break;
        }
        let t_window = Instant::now();
        if memory.observe(&state) {
            // Progress is judged against the map as it is now.
            best_distance = best_distance.max(memory.distance_to_go(state.position));
        }
        let req = WindowRequest {
            state,
            goal: mission.goal,
            field: &mission.field,
            config,
            guide: memory.guide.as_ref(),
            warm_start: previous.as_ref().map(|p| &p[1..]),
            deadline,
        };
        // Fly on along the last safe plan while it lasts and stays clear of
        // everything in view now (only looked at when the window fails).
        let fly_on = || {
            previous.as_ref().filter(|p| p.len() >= 2).and_then(|p| {
                let view = mission.field.in_view(
                    state.position,
                    state.time,
                    dt,
                    config.field_of_view(),
                    config.safety_margin,
                );
                let verdict = check_chain(
                    &[p[1].curve],
                    state.time,
                    &config.limits,
                    &view.obstacles,
                    false,
                    &Tolerance::default(),
                );
                verdict.is_feasible().then(|| p[1..].to_vec())
            })
        };
        let mut planned = plan_window_accounted(&req);
        let mut fallback = None;
        // The work of a failed attempt still counts in the window's stats.
        let mut spent = Effort::default();
        if let Err(failure) = &planned {
            spent.add(failure);
            fallback = fly_on();
            if fallback.is_none() && config.viability_tail > 0 {
                // Nothing left to fly on: a plan without the tail beats none.
                planned = plan_window_accounted(&WindowRequest {
                    warm_start: None,
                    ..req
                });
                if let Err(failure) = &planned {
                    spent.add(failure);
                }
            }
        }
        let planned = planned.map_err(|failure| failure.error);
        let (segment, arrived) = match planned {
            Ok(plan) => {
                let seg = plan.segments[0];
                let arrived = plan.reaches_goal && plan.segments.len() == 1;
                windows.push(report(
                    index,
                    state.time,
                    WindowOutcome::Planned,
                    Some(&plan),
                    &spent,
                    None,
                    plan.wall_time_ms,
                ));
                previous = Some([plan.segments, plan.tail].concat());
                (seg, arrived)
            }
            Err(PlanError::InvalidInput { field, reason }) if index == 0 => {
                return Err(PlanError::InvalidInput { field, reason });
            }
            Err(err) => {
                let wall = t_window.elapsed().as_secs_f64() * 1e3;
                match fallback {
                    Some(rest) => {
                        windows.push(report(
                            index,
                            state.time,
                            WindowOutcome::FlewPreviousPlan,
                            None,
                            &spent,
                            Some(err.to_string()),
                            wall,
                        ));
                        let seg = rest[0];
                        let arrived =
                            rest.len() == 1 && (seg.curve.p[2] - mission.goal).norm() < 1e-9;
                        previous = Some(rest);
                        (seg, arrived)
                    }
                    None => {
                        windows.push(report(
                            index,
                            state.time,
                            WindowOutcome::Failed,
                            None,
                            &spent,
                            Some(err.to_string()),
                            wall,
                        ));
                        status = if matches!(err, PlanError::Deadline { .. }) {
                            MissionStatus::Deadline
                        } else {
                            MissionStatus::NoFeasiblePlan
                        };
                        reason = Some(format!("window {index} at t = {:.1} s: {err}", state.time));
                        break;
                    }
                }
            }
        };
        flown.push(segment);
        state = State {
            position: segment.curve.p[2],
            velocity: Some(segment.end_velocity()),
            time: segment.end_time(),
        };
        if arrived {
            status = MissionStatus::ReachedGoal;
            break;
        }
        let d = memory.distance_to_go(state.position);
        if d < best_distance - 1e-6 {
            best_distance = d;
            since_progress = 0;
        } else {
            since_progress += 1;
            // Stuck in front of a corridor the aircraft cannot fly: give it
            // up and follow the next-best way round, a few times at most.
            if since_progress >= reroute_after
                && reroutes < MAX_REROUTES
                && memory.exclude_corridor(state.position, reroute_reach)
            {
                reroutes += 1;
                best_distance = memory.distance_to_go(state.position);
                since_progress = 0;
            } else if since_progress >= stall_limit {
                status = MissionStatus::Stuck;
                reason = Some(format!("no progress toward the goal in {stall_limit} windows; closest approach {best_distance:.2} m to go"));
                break;
            }
        }
    }
    if status == MissionStatus::StepBudgetExhausted {
        reason = Some(format!(
            "the goal was not reached within {} windows",
            mission.step_budget()
        ));
    }
    let metrics = mission.metrics(&flown);
    Ok(MissionResult {
        status,
        reason,
        reroutes,
        segments: flown,
        windows,
        metrics,
        wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
    })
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

/// Optimises the whole mission at once with every obstacle known (the
/// paper's sec. III.D comparison). It starts from the receding-horizon
/// mission and tries its segment count and one fewer; the best exact
/// objective among feasible results wins.
pub fn plan_full_knowledge(
    mission: &Mission,
    deadline: Option<Instant>,
) -> Result<MissionResult, PlanError> {
    let began = Instant::now();
    let receding = plan_mission(mission, deadline)?;
    if !receding.reached_goal() {
        return Ok(MissionResult {
            reason: Some(format!(
                "full knowledge starts from the receding-horizon mission, which did not arrive: {}",
                receding.reason.clone().unwrap_or_default()
            )),
            wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
            ..receding
        });
    }
    let config = &mission.config;
    let dt = config.limits.segment_time;
    let inflated: Vec<_> = mission
        .field
        .obstacles
        .iter()
        .map(|o| crate::Obstacle {
            radius: o.radius + config.safety_margin,
            ..*o
        })
        .collect();
    let rh_curves: Vec<QuadBezier> = receding.segments.iter().map(|s| s.curve).collect();
    let short_last = rh_curves
        .last()
        .is_some_and(|c| c.arc_length() < config.limits.min_length);
    let n = rh_curves.len();
    let settings = ScpSettings {
        max_iterations: 200,
        ..config.scp
    };
    let mut best: Option<(f64, Vec<QuadBezier>, ScpStats)> = None;
    let counts: Vec<usize> = if config.objective == Objective::Time {
        vec![n, n.saturating_sub(1), n.saturating_sub(2)]
    } else {
        vec![n, n.saturating_sub(1), n + 1]
    };
    for count in counts.into_iter().filter(|&c| c >= 1) {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let problem = WindowProblem {
            start: mission.start,
            start_tangent: mission.start_velocity.map(|v| v * (0.5 * dt)),
            start_time: 0.0,
            segments: count,
            tail: 0,
            goal: mission.goal,
            terminal: true,
            guide: None,
            loiter_radius: None,
            short_last,
            obstacles: &inflated,
            limits: config.limits,
            cost: config.cost(),
            settings,
        };
        let z0 = if count == n {
            problem.decision_vector(&rh_curves)
        } else {
            let pts = resample(&rh_curves, count);
            let mut z = Vec::new();
            if problem.start_tangent.is_none() {
                let p1 = rh_curves[0].p[0] + (pts[0] - rh_curves[0].p[0]) * 0.5;
                z.extend([p1.x, p1.y]);
            }
            for p in &pts[..count - 1] {
                z.extend([p.x, p.y]);
            }
            z
        };
        let outcome = Solver::new(&problem).run(z0, deadline);
        if outcome.verdict.is_feasible() && best.as_ref().is_none_or(|b| outcome.objective < b.0) {
            best = Some((outcome.objective, outcome.curves, outcome.stats));
        }
    }
    let (curves, stats) = match best {
        Some((_, c, s)) => (c, s),
        // The receding-horizon mission is itself a feasible full plan.
        None => (rh_curves, ScpStats::default()),
    };
    let segments: Vec<Segment> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| Segment {
            curve: *c,
            start_time: i as f64 * dt,
            duration: dt,
        })
        .collect();
    let wall = began.elapsed().as_secs_f64() * 1e3;
    Ok(MissionResult {
        status: MissionStatus::ReachedGoal,
        reason: None,
        reroutes: 0,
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
            obstacles_in_view: inflated.len(),
            wall_time_ms: wall,
            reason: None,
        }],
        segments,
        wall_time_ms: wall,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn giving_up_a_corridor_sends_the_guide_the_next_best_way() {
        let mut s = Scenario::wall_with_gap(8.0);
        s.guidance = Guidance::ShortestPath;
        let mission = s.mission();
        let mut memory = MapMemory::new(&mission, None);
        let x = Vec2::new(35.0, 35.0);
        memory.observe(&State {
            position: x,
            velocity: None,
            time: 0.0,
        });
        let before = memory.distance_to_go(x);
        let first_leg = memory.guide.as_ref().and_then(|g| g.cost_to_go(x));
        assert!(memory.exclude_corridor(x, 20.0));
        let after = memory.distance_to_go(x);
        let new_leg = memory.guide.as_ref().and_then(|g| g.cost_to_go(x));
        assert!(after > before + 1.0, "{after} vs {before}");
        assert_ne!(first_leg.map(|t| t.waypoint), new_leg.map(|t| t.waypoint));
        // The blocker is for the guide only: the mission's obstacles are as sent.
        assert_eq!(mission.field.len(), s.static_obstacles.len());
    }
}
