//! The receding-horizon mission as a state machine: each `step` plans one
//! window from the current state (or flies on along the previous plan when
//! the window fails), flies its first segment, and asks the stuck detector
//! whether the mission is still getting closer.

use super::committed::Committed;
use super::memory::MapMemory;
use super::stuck::{StuckDetector, StuckSettings};
use super::{Mission, MissionResult, MissionStatus, WindowOutcome, WindowReport};
use crate::backup::still_clear;
use crate::horizon::{
    plan_window_accounted, Leg, Segment, State, WindowFailure, WindowPlan, WindowRequest,
};
use crate::scp::ScpStats;
use crate::waypoint::{Waypoint, WaypointPass};
use crate::PlanError;
use std::time::Instant;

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

/// The record of window `index`, planned at `time`, with the work of its
/// failed attempts and, when it planned, of its plan.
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

/// How a mission ended, and why when not at the goal.
pub(super) struct Ending {
    pub status: MissionStatus,
    pub reason: Option<String>,
}

/// What one window's planning came to.
struct Attempt {
    planned: Result<WindowPlan, PlanError>,
    /// The rest of the previous commitment, when the window failed and it
    /// is still clear of everything in view.
    fallback: Option<Committed>,
    /// The work of the failed attempts.
    spent: Effort,
    /// Where the next window carries the rescue on
    /// (`WindowRequest::resume_after`).
    resume_after: usize,
}

/// What a step does after planning.
enum Next {
    Fly { segment: Segment, arrived: bool },
    End(Ending),
}

/// A mission in flight.
pub(super) struct MissionRun<'m> {
    mission: &'m Mission,
    deadline: Option<Instant>,
    memory: MapMemory<'m>,
    stuck: StuckDetector,
    state: State,
    flown: Vec<Segment>,
    windows: Vec<WindowReport>,
    /// What the aircraft is committed to, its first segment the one flown
    /// last.
    previous: Option<Committed>,
    /// Windows to treat as failed (fault injection).
    fails: &'m dyn Fn(usize) -> bool,
    /// The waypoints passed so far, and where; the next one to pass is
    /// `waypoints[passes.len()]`.
    passes: Vec<WaypointPass>,
    /// Where the next window carries the rescue on: how far the windows
    /// before it got when their solve budgets ran out without a plan.
    resume_after: usize,
}

impl<'m> MissionRun<'m> {
    /// At the mission's start, nothing flown or seen.
    pub fn new(
        mission: &'m Mission,
        deadline: Option<Instant>,
        fails: &'m dyn Fn(usize) -> bool,
    ) -> Self {
        MissionRun {
            mission,
            deadline,
            memory: MapMemory::new(mission, deadline),
            stuck: StuckDetector::new(StuckSettings::for_config(&mission.config)),
            state: State {
                position: mission.start,
                velocity: mission.start_velocity,
                time: 0.0,
            },
            flown: Vec::new(),
            windows: Vec::new(),
            previous: None,
            fails,
            passes: Vec::new(),
            resume_after: 0,
        }
    }

    /// Window `index`: plan, fly one segment, judge progress. `Some` when
    /// the mission ends here; an error only for invalid input.
    pub fn step(&mut self, index: usize) -> Result<Option<Ending>, PlanError> {
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Ok(Some(Ending {
                status: MissionStatus::Deadline,
                reason: Some("the time budget ran out before the goal was reached".into()),
            }));
        }
        let t_window = Instant::now();
        if self.memory.observe(&self.state) {
            self.stuck
                .map_grew(self.memory.distance_to_go(self.state.position));
        }
        let attempt = if (self.fails)(index) {
            self.injected_failure()
        } else {
            self.attempt()
        };
        self.resume_after = attempt.resume_after;
        let (segment, arrived) = match self.take(index, attempt, t_window)? {
            Next::Fly { segment, arrived } => (segment, arrived),
            Next::End(ending) => return Ok(Some(ending)),
        };
        self.fly(segment);
        if arrived && self.route_done() {
            return Ok(Some(Ending {
                status: MissionStatus::ReachedGoal,
                reason: None,
            }));
        }
        let stuck = self
            .stuck
            .after_segment(&mut self.memory, self.state.position);
        // Given up, the aircraft keeps to its commitment: it holds.
        let backup = self.mission.config.backup;
        Ok(stuck.map(|reason| Ending {
            status: MissionStatus::Holding,
            reason: Some(if backup {
                reason
            } else {
                format!("{reason}; backups are off, so no holding pattern was verified")
            }),
        }))
    }

    /// Plans the window from the current state; when that fails, looks for
    /// the rest of the previous plan to fly on, and without one tries again
    /// without the warm start.
    fn attempt(&self) -> Attempt {
        let mission = self.mission;
        let mut req = WindowRequest {
            state: self.state,
            goal: mission.goal,
            field: &mission.field,
            config: &mission.config,
            guide: self.memory.guide.as_ref(),
            guide_cache: None,
            warm_start: self
                .previous
                .as_ref()
                .map(|p| p.plan_rest())
                .filter(|rest| !rest.is_empty()),
            deadline: self.deadline,
            leg: None,
            // A commitment with a verified backup to fly on bounds the
            // window's work; without backups it may end where nothing is.
            solves_left: self
                .previous
                .as_ref()
                .filter(|_| mission.config.backup)
                .map(|_| mission.config.solve_budget),
            resume_after: self.resume_after,
        };
        // The work of a failed attempt still counts in the window's stats.
        let mut spent = Effort::default();
        if let Some(w) = self.next_waypoint() {
            req.goal = w.position;
            req.leg = Some(Leg {
                via: None,
                goal_is_waypoint: true,
            });
            if w.within_reach(
                &mission.config,
                self.memory.distance_to_go(self.state.position),
            ) {
                // Pass it on the way to the point after it; if no plan
                // does, head for it as before and try again next window.
                let after = self.mission.route().nth(self.passes.len() + 1);
                let passing = WindowRequest {
                    goal: after.unwrap_or(mission.goal),
                    guide: self.memory.ahead_guide.as_ref(),
                    leg: Some(Leg {
                        via: Some(w),
                        goal_is_waypoint: self.passes.len() + 1 < mission.waypoints.len(),
                    }),
                    ..req
                };
                match plan_window_accounted(&passing) {
                    Ok(plan) => {
                        return Attempt {
                            planned: Ok(plan),
                            fallback: None,
                            spent,
                            resume_after: 0,
                        }
                    }
                    Err(failure) => spent.add(&failure),
                }
            }
        }
        req.solves_left = req
            .solves_left
            .map(|left| left.saturating_sub(spent.stats.solves));
        let mut planned = plan_window_accounted(&req);
        let mut fallback = None;
        let mut resume_after = 0;
        if let Err(failure) = &planned {
            spent.add(failure);
            resume_after = failure.resume_after.unwrap_or(0);
            fallback = self.fly_on();
            if fallback.is_none() && mission.config.viability_tail > 0 {
                // Nothing left to fly on: a plan without the tail beats none.
                planned = plan_window_accounted(&WindowRequest {
                    warm_start: None,
                    solves_left: None,
                    ..req
                });
                if let Err(failure) = &planned {
                    spent.add(failure);
                }
            }
        }
        Attempt {
            planned: planned.map_err(|failure| failure.error),
            fallback,
            spent,
            resume_after,
        }
    }

    /// The next waypoint to pass, if any is left.
    fn next_waypoint(&self) -> Option<Waypoint> {
        self.mission.waypoints.get(self.passes.len()).copied()
    }

    /// Every waypoint has been passed: arriving at the goal ends the
    /// mission.
    fn route_done(&self) -> bool {
        self.passes.len() == self.mission.waypoints.len()
    }

    /// A window told to fail: no plan, only the commitment to fly on.
    fn injected_failure(&self) -> Attempt {
        Attempt {
            planned: Err(PlanError::Infeasible {
                reason: "failure injected".into(),
            }),
            fallback: self.fly_on(),
            spent: Effort::default(),
            resume_after: 0,
        }
    }

    /// The rest of the commitment, one segment on, if all of it is still
    /// clear of everything in view now: in a static world it always is, as
    /// its backup was verified inside sensed space, but a moving obstacle
    /// seen since may cross it. Only looked at when the window fails.
    fn fly_on(&self) -> Option<Committed> {
        let rest = self.previous.as_ref()?.advanced()?;
        let config = &self.mission.config;
        still_clear(
            &rest.chain,
            &self.state,
            &self.mission.field,
            config,
            rest.short_last,
        )
        .then_some(rest)
    }

    /// Records the window and takes the segment to fly from its plan, or
    /// from the previous plan when it failed; without either the mission
    /// ends.
    fn take(
        &mut self,
        index: usize,
        attempt: Attempt,
        t_window: Instant,
    ) -> Result<Next, PlanError> {
        match attempt.planned {
            Ok(plan) => {
                let segment = plan.segments[0];
                let arrived = plan.reaches_goal && plan.segments.len() == 1;
                self.windows.push(report(
                    index,
                    self.state.time,
                    WindowOutcome::Planned,
                    Some(&plan),
                    &attempt.spent,
                    None,
                    plan.wall_time_ms,
                ));
                self.previous = Some(Committed::from_plan(&plan));
                Ok(Next::Fly { segment, arrived })
            }
            Err(PlanError::InvalidInput { field, reason }) if index == 0 => {
                Err(PlanError::InvalidInput { field, reason })
            }
            Err(err) => {
                Ok(self.without_plan(index, err, attempt.fallback, &attempt.spent, t_window))
            }
        }
    }

    /// A window that found no plan: fly on along the commitment, or end.
    fn without_plan(
        &mut self,
        index: usize,
        err: PlanError,
        fallback: Option<Committed>,
        spent: &Effort,
        t_window: Instant,
    ) -> Next {
        let wall = t_window.elapsed().as_secs_f64() * 1e3;
        let time = self.state.time;
        let Some(rest) = fallback else {
            self.windows.push(report(
                index,
                time,
                WindowOutcome::Failed,
                None,
                spent,
                Some(err.to_string()),
                wall,
            ));
            let status = if matches!(err, PlanError::Deadline { .. }) {
                MissionStatus::Deadline
            } else {
                MissionStatus::NoSafePlan
            };
            return Next::End(Ending {
                status,
                reason: Some(format!("window {index} at t = {time:.1} s: {err}")),
            });
        };
        let outcome = if rest.holding() {
            WindowOutcome::Held
        } else {
            WindowOutcome::FlewPreviousPlan
        };
        self.windows.push(report(
            index,
            time,
            outcome,
            None,
            spent,
            Some(err.to_string()),
            wall,
        ));
        let segment = rest.chain[0];
        let arrived = rest.chain.len() == 1
            && rest.lap_len == 0
            && (segment.curve.p[2] - self.mission.goal).norm() < 1e-9;
        self.previous = Some(rest);
        Next::Fly { segment, arrived }
    }

    /// The aircraft is flying its holding pattern.
    pub fn holding(&self) -> bool {
        self.previous.as_ref().is_some_and(|p| p.holding())
    }

    /// Flies `segment`: the aircraft is at its end, at its end velocity.
    fn fly(&mut self, segment: Segment) {
        while let Some(pass) = self
            .next_waypoint()
            .and_then(|w| w.passed_by(&segment, self.passes.len()))
        {
            self.passes.push(pass);
            let mut ahead = self.mission.route().skip(self.passes.len());
            let goal = ahead.next().unwrap_or(self.mission.goal);
            self.memory.next_leg(goal, ahead.next());
            self.stuck
                .new_leg(self.memory.distance_to_go(segment.curve.p[2]));
        }
        self.flown.push(segment);
        self.state = State {
            position: segment.curve.p[2],
            velocity: Some(segment.end_velocity()),
            time: segment.end_time(),
        };
    }

    /// The mission's result, ended as `ending`, timed from `began`.
    pub fn finish(self, ending: Ending, began: Instant) -> MissionResult {
        let metrics = self.mission.metrics(&self.flown);
        // What the aircraft is left to fly: none after arriving.
        let backup = match (&self.previous, ending.status) {
            (_, MissionStatus::ReachedGoal) | (None, _) => Vec::new(),
            (Some(p), _) => p.chain[1..].to_vec(),
        };
        MissionResult {
            status: ending.status,
            backup,
            reason: ending.reason,
            reroutes: self.stuck.reroutes,
            segments: self.flown,
            windows: self.windows,
            metrics,
            wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
            waypoints_passed: self.passes,
        }
    }
}
