//! One receding-horizon window: which obstacles it sees, its starting
//! guesses, the multi-start solve, and the arrival rule.

use crate::aircraft::Aircraft;
use crate::bezier::{QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point};
use crate::guidance::{Circle, Guidance, GuideCache, GuideMap};
use crate::objectives::{CostContext, Objective};
use crate::obstacles::ObstacleField;
use crate::scp::{ScpSettings, ScpStats, Solver, WindowProblem};
use crate::{Limits, PlanError};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything that shapes a plan besides the state and the obstacles.
#[derive(Debug, Clone, Copy)]
pub struct PlannerConfig {
    pub limits: Limits,
    pub aircraft: Aircraft,
    pub objective: Objective,
    /// m, the segments planned per window (the first is flown).
    pub segments_per_window: usize,
    /// Obstacles whose boundary is farther than this from the UAV are not
    /// seen, m. `None` means the paper's m·ℓ_max.
    pub field_of_view: Option<f64>,
    /// Added to every obstacle radius, m.
    pub safety_margin: f64,
    pub start_policy: StartPolicy,
    /// Straight-line cost-to-go (the paper) or shortest path around the
    /// remembered static obstacles.
    pub guidance: Guidance,
    /// Prefer plans that end with room to hold (soft term in the SCP, then
    /// the choice among the regular starts). Off by default: it costs SCP
    /// iterations and more starts (1.1–1.6× the window time) and 4–6% of the
    /// objective; with shortest-path guidance it raises arrival on the trap
    /// and dense fields (docs/benchmarks.md, study 8).
    pub room_to_hold: bool,
    /// Unscored segments each window must also find flyable beyond its m,
    /// so that it does not end where no next window can go on (recursive
    /// feasibility against the obstacles in view). 0 is the paper.
    pub viability_tail: usize,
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
            viability_tail: 1,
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
    /// first feasible one. The default: about 10× less work per window, and
    /// it arrives at least as often (docs/benchmarks.md, studies 1 and 8).
    FirstFeasible,
}

/// Maximum number of segments a window may plan.
pub const MAX_SEGMENTS_PER_WINDOW: usize = 8;

/// Maximum length of the viability tail, segments.
pub const MAX_VIABILITY_TAIL: usize = 3;

impl PlannerConfig {
    pub fn field_of_view(&self) -> f64 {
        self.field_of_view
            .unwrap_or(self.segments_per_window as f64 * self.limits.max_length)
    }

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

/// Where the UAV is when a window is planned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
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
    pub curve: QuadBezier,
    pub start_time: f64,
    pub duration: f64,
}

impl Segment {
    pub fn end_time(&self) -> f64 {
        self.start_time + self.duration
    }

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

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartReport {
    pub kind: StartKind,
    /// Segments in the window this start solved (fewer when arriving).
    pub segments: usize,
    pub feasible: bool,
    pub objective: f64,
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
    /// The plan ends exactly at the goal.
    pub reaches_goal: bool,
    /// The last segment is shorter than ℓ_min (the arrival fallback).
    pub short_last: bool,
    /// The plan reaches the goal or ends with room to hold (a clear loiter
    /// circle); false when only plans that may lead into a pocket were found.
    pub room_to_hold: bool,
    pub objective_value: f64,
    pub winning_start: StartKind,
    pub starts: Vec<StartReport>,
    pub stats: ScpStats,
    /// Least exact clearance to the obstacles this window saw, m.
    pub min_clearance: f64,
    /// Obstacles the window saw.
    pub obstacles_in_view: usize,
    /// The time budget ran out before every start was tried.
    pub deadline_reached: bool,
    /// The cost-to-go this window used: the requested guidance, or `Paper`
    /// when the guide could not be built in time (see `warnings`).
    pub guidance: Guidance,
    /// Anything the planner did other than asked, and why.
    pub warnings: Vec<String>,
    pub wall_time_ms: f64,
}

/// Inputs of one window, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct WindowRequest<'a> {
    pub state: State,
    pub goal: Vec2,
    pub field: &'a ObstacleField,
    pub config: &'a PlannerConfig,
    /// The guide built from the remembered map; `None` with shortest-path
    /// guidance builds one from the request's static obstacles.
    pub guide: Option<&'a GuideMap>,
    /// A guess to start from, normally the previous window's look-ahead
    /// segments (its plan without the segment just flown). Only its end
    /// points are used, so a stale or inexact guess is harmless.
    pub warm_start: Option<&'a [Segment]>,
    pub deadline: Option<Instant>,
}

fn angle_of(v: &Vec2) -> f64 {
    v.y.atan2(v.x)
}

fn unit(angle: f64) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI
}

/// A guess built by steering: each segment's end tangent turns toward
/// `target(i)` by at most `max_turn`.
fn steer(
    problem: &WindowProblem,
    target: &dyn Fn(usize, Vec2) -> f64,
    length: f64,
    max_turn: f64,
) -> Vec<QuadBezier> {
    let first_heading = || target(0, problem.start);
    chain_by_turns(problem, length, &first_heading, &mut |i, p1, heading| {
        wrap(target(i, p1) - heading).clamp(-max_turn, max_turn)
    })
}

/// A chain whose segment i turns its end tangent by `turn(i, P1, heading)`
/// from the incoming heading, with the chain's C1 rule deciding the middle
/// control points, so the guess is a valid chain by construction. Each
/// segment of `length` is split between its legs so that neither is under
/// 30% of it. Without a start velocity the chain sets off along
/// `first_heading()`, only then evaluated.
fn chain_by_turns(
    problem: &WindowProblem,
    length: f64,
    first_heading: &dyn Fn() -> f64,
    turn: &mut dyn FnMut(usize, Vec2, f64) -> f64,
) -> Vec<QuadBezier> {
    let mut p0 = problem.start;
    let mut d_prev = problem
        .start_tangent
        .unwrap_or_else(|| unit(first_heading()) * (0.5 * length));
    let mut out = Vec::with_capacity(problem.total_segments());
    for i in 0..problem.total_segments() {
        let heading = angle_of(&d_prev);
        let p1 = p0 + d_prev;
        let half = (length - d_prev.norm()).clamp(0.3 * length, 0.7 * length);
        let d = unit(heading + turn(i, p1, heading)) * half;
        let p2 = p1 + d;
        out.push(QuadBezier::new(p0, p1, p2));
        p0 = p2;
        d_prev = d;
    }
    out
}

/// The segment length the objective prefers when nothing is in the way.
fn cruise_length(config: &PlannerConfig) -> f64 {
    let l = &config.limits;
    let mid = 0.5 * (l.min_length + l.max_length);
    let preferred = match config.objective {
        Objective::Length => mid,
        Objective::Time => l.max_length,
        Objective::Energy => config.aircraft.optimal_cruise().0 * l.segment_time,
    };
    preferred.clamp(
        l.min_length + 0.05 * (l.max_length - l.min_length),
        l.max_length - 0.05 * (l.max_length - l.min_length),
    )
}

fn guesses(
    problem: &WindowProblem,
    config: &PlannerConfig,
    warm_start: Option<&[Segment]>,
) -> Vec<(StartKind, Vec<f64>)> {
    let goal_dir = reference_heading(problem);
    // An arriving window's chain ends at the goal: its guesses split the
    // distance left rather than cruise (near ℓ_max for time), which would
    // lay 44 m of guess toward a goal 31 m away and leave the SCP to shrink
    // every segment (measured: most of the costly arriving windows).
    let l = if problem.terminal {
        let lim = &config.limits;
        let span = lim.max_length - lim.min_length;
        ((problem.goal - problem.start).norm() / problem.segments as f64)
            .clamp(lim.min_length + 0.05 * span, lim.max_length - 0.05 * span)
    } else {
        cruise_length(config)
    };
    let r = config.limits.min_turn_radius.max(1e-6);
    let max_turn = (l / (2.5 * r)).min(1.0);
    let m = problem.segments as f64;
    let to_goal = |p: Vec2| heading_from(problem, p);
    let mut out = Vec::new();
    if let Some(prev) = warm_start.filter(|p| !p.is_empty()) {
        let mut curves: Vec<QuadBezier> = prev.iter().map(|s| s.curve).collect();
        curves[0].p[0] = problem.start;
        curves.truncate(problem.total_segments());
        while curves.len() < problem.total_segments() {
            let last = *curves.last().expect("at least one segment");
            let p0 = last.p[2];
            let p1 = p0 * 2.0 - last.p[1];
            let p2 = p0 + unit(to_goal(p0)) * cruise_length(config);
            curves.push(QuadBezier::new(p0, p1, p2));
        }
        if problem.terminal {
            curves.last_mut().expect("at least one segment").p[2] = problem.goal;
        }
        out.push((StartKind::Previous, problem.decision_vector(&curves)));
    }
    if let (Some(guide), false) = (problem.guide, problem.terminal) {
        let follow = steer(
            problem,
            &|_, p| {
                guide
                    .aim(p, l, 0.5 * r)
                    .map_or(goal_dir, |a| angle_of(&(a - p)))
            },
            l,
            max_turn,
        );
        out.push((StartKind::Guide, problem.decision_vector(&follow)));
    }
    let goal_directed = steer(problem, &|_, _| goal_dir, l, max_turn);
    out.push((
        StartKind::GoalDirected,
        problem.decision_vector(&goal_directed),
    ));
    let quarter = std::f64::consts::FRAC_PI_4;
    for (kind, side) in [(StartKind::CurveRight, -1.0), (StartKind::CurveLeft, 1.0)] {
        let c = steer(
            problem,
            &|i, _| goal_dir + side * quarter * (i as f64 + 1.0) / m,
            l,
            max_turn,
        );
        out.push((kind, problem.decision_vector(&c)));
    }
    out
}

/// How far a guess is from meeting the limits (`Verdict::extent`).
fn violation_extent(problem: &WindowProblem, z: &[f64]) -> f64 {
    problem.verify(&problem.curves(z)).extent(&problem.limits)
}

/// The warm start gives way to the guide-following guess when it breaks the
/// limits by this much more (metres, `violation_extent`).
const WARM_START_YIELD: f64 = 0.5;

/// Puts `other` (the guide-following guess while receding, the goal-directed
/// one when arriving, each second in line) before the warm start when the
/// warm start is the further from feasible: its appended segment or a newly
/// seen obstacle can leave it far off, and a start that fails costs several
/// solves before the next is tried. On 1,000 Rust-seeded fields the receding
/// rule cut solves per window by 17–28% at the same arrivals (2,990 of
/// 3,000) and the mean optimised length by 0.7%; putting whichever regular
/// guess breaks the limits least first arrived as often but flew 0.4–1.3%
/// worse.
fn warm_start_yields_to(
    other: StartKind,
    problem: &WindowProblem,
    starts: &mut [(StartKind, Vec<f64>)],
) {
    if let [(StartKind::Previous, warm), (kind, z), ..] = starts {
        if *kind == other
            && violation_extent(problem, warm) > violation_extent(problem, z) + WARM_START_YIELD
        {
            starts.swap(0, 1);
        }
    }
}

/// The heading the paper's guesses are built around: the goal line, or with
/// a guide the line to its first waypoint.
fn reference_heading(problem: &WindowProblem) -> f64 {
    heading_from(problem, problem.start)
}

/// The heading from `p` toward the goal (arriving windows) or the guide's
/// first waypoint seen from `p`.
fn heading_from(problem: &WindowProblem, p: Vec2) -> f64 {
    let w = if problem.terminal {
        problem.goal
    } else {
        problem.to_go(p).waypoint
    };
    angle_of(&(w - p))
}

fn fan_guesses(problem: &WindowProblem, config: &PlannerConfig) -> Vec<(StartKind, Vec<f64>)> {
    let goal_dir = reference_heading(problem);
    let r = config.limits.min_turn_radius.max(1e-6);
    let mut out = Vec::new();
    for offset in [
        0.4, -0.4, 0.8, -0.8, 1.2, -1.2, 1.7, -1.7, 2.3, -2.3, 2.9, -2.9,
    ] {
        for l in [cruise_length(config), config.limits.min_length * 1.02] {
            let max_turn = (l / (2.5 * r)).min(1.0);
            let c = steer(problem, &|_, _| goal_dir + offset, l, max_turn);
            out.push((StartKind::Fan(offset), problem.decision_vector(&c)));
        }
    }
    out.extend(turn_back_guesses(problem, config));
    out
}

/// The largest turn θ one symmetric segment with legs `half_leg` can make
/// within `turn_radius`: its curvature peaks mid-segment at
/// sin(θ/2) / (h·cos²(θ/2)), which rises with θ.
fn tightest_turn(half_leg: f64, turn_radius: f64) -> f64 {
    let peak = |x: f64| x.sin() / (half_leg * x.cos().powi(2));
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2 - 1e-9);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if peak(mid) * turn_radius <= 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    2.0 * lo
}

/// Rescue guesses for a dead end seen too late to avoid: turn round to
/// either side as tightly as the limits allow, at once or after veering
/// 0.5 rad the other way first (a teardrop, which needs less width), at
/// 0.89 and 1.03 of the tightest symmetric turn (1.3 and 1.5 rad a segment
/// at the default limits; the SCP loosens the second where the unequal legs
/// of the first segment make it too tight). Those two rates rescued the most
/// in measurement: 0.9/1.0 and 1.0/1.1 each arrived in one fewer of the 72
/// corridor missions below. The fan's guesses turn at most 1 rad a segment
/// at cruise length, a turn-round some 25 m wide: in half of the dead-end
/// corridors 20–36 m wide and deeper than the field of view, every window
/// that saw the end failed from them and the aircraft flew on into it. With
/// these, guided missions flew out of 23 of 24 corridors 20–32 m wide and
/// 40–60 m deep (three objectives) against 13 before, and out of 35 of 36 of
/// a second set (20–36 m wide, 50–70 m deep, turned up to ±0.3 rad from the
/// straight line) against 18 before.
fn turn_back_guesses(
    problem: &WindowProblem,
    config: &PlannerConfig,
) -> Vec<(StartKind, Vec<f64>)> {
    let lim = &config.limits;
    let length = lim.min_length + 0.4 * (lim.max_length - lim.min_length);
    let tightest = tightest_turn(0.5 * length, lim.min_turn_radius.max(1e-6));
    let mut out = Vec::new();
    for rate in [0.89 * tightest, 1.03 * tightest] {
        for lead in [0.0, 0.5] {
            for side in [1.0, -1.0] {
                let c = turning_chain(problem, length, -side * lead, side * rate);
                out.push((
                    StartKind::TurnBack(side * rate),
                    problem.decision_vector(&c),
                ));
            }
        }
    }
    out
}

/// A chain that turns by `first` in its first segment, then by `rate` a
/// segment until its heading has reversed (turned π net in the direction of
/// `rate`), then flies straight.
fn turning_chain(problem: &WindowProblem, length: f64, first: f64, rate: f64) -> Vec<QuadBezier> {
    let mut turned = 0.0;
    chain_by_turns(
        problem,
        length,
        &|| reference_heading(problem),
        &mut |i, _, _| {
            let turn = if i == 0 && first != 0.0 {
                first
            } else {
                rate.signum() * rate.abs().min((std::f64::consts::PI - turned).max(0.0))
            };
            turned += turn * rate.signum();
            turn
        },
    )
}

/// Whether the chain ends where the aircraft could hold: a circle of the
/// loiter radius, tangent to the final heading on either side, clear of every
/// static obstacle in view. A plan that ends without one may have flown into
/// a pocket that no later window can leave, so among the starts solved such
/// plans are kept only when no other is feasible. A heuristic, not a proof of recursive
/// feasibility: moving obstacles and unseen ones are not considered.
fn ends_with_room_to_hold(
    curves: &[QuadBezier],
    obstacles: &[crate::Obstacle],
    radius: f64,
) -> bool {
    let Some(last) = curves.last() else {
        return true;
    };
    let d = last.derivative(1.0);
    if d.norm() < 1e-9 {
        return false;
    }
    let normal = Vec2::new(-d.y, d.x) / d.norm();
    [1.0, -1.0].iter().any(|side| {
        let centre = last.p[2] + normal * (side * radius);
        obstacles
            .iter()
            .filter(|o| o.is_static())
            .all(|o| (o.center - centre).norm() >= o.radius + radius)
    })
}

struct Best {
    curves: Vec<QuadBezier>,
    /// Ranks as safe: holds, or the preference is off.
    safe: bool,
    /// Terminal, or ends with room to hold (see `ends_with_room_to_hold`).
    holds: bool,
    objective: f64,
    kind: StartKind,
    /// Segments before the viability tail.
    planned: usize,
    terminal: bool,
    short_last: bool,
    min_clearance: f64,
}

/// What a window's search has found so far, over every start it solved.
struct Search {
    deadline: Option<Instant>,
    /// Radius of the holding circle that `room_to_hold` checks.
    loiter: f64,
    best: Option<Best>,
    reports: Vec<StartReport>,
    stats: ScpStats,
    deadline_reached: bool,
}

impl Search {
    /// Solves `problem` from each start in turn, keeping the best feasible
    /// plan; `stop_at_first` ends at the first one that ranks as safe.
    fn solve(
        &mut self,
        problem: &WindowProblem,
        starts: Vec<(StartKind, Vec<f64>)>,
        stop_at_first: bool,
        prefer_hold: bool,
    ) {
        for (kind, z0) in starts {
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                self.deadline_reached = true;
                return;
            }
            let outcome = Solver::new(problem).receding().run(z0, self.deadline);
            self.stats.absorb(&outcome.stats);
            let feasible = outcome.verdict.is_feasible();
            let holds = feasible
                && (problem.terminal
                    || ends_with_room_to_hold(
                        problem.scored(&outcome.curves),
                        problem.obstacles,
                        self.loiter,
                    ));
            // Without the preference every feasible plan ranks as if it held.
            let safe = holds || (feasible && !prefer_hold);
            // Compare across arrival choices on the exact objective; the time
            // objective of an arriving window is its segment count.
            self.reports.push(StartReport {
                kind,
                segments: problem.segments,
                feasible,
                objective: outcome.objective,
                stats: outcome.stats,
            });
            let better = |b: &Best| {
                (safe && !b.safe) || (safe == b.safe && outcome.objective < b.objective - 1e-12)
            };
            if feasible && self.best.as_ref().is_none_or(better) {
                self.best = Some(Best {
                    curves: outcome.curves,
                    safe,
                    holds,
                    objective: outcome.objective,
                    kind,
                    planned: problem.segments,
                    terminal: problem.terminal,
                    short_last: problem.short_last,
                    min_clearance: outcome.verdict.min_clearance,
                });
                if stop_at_first && safe {
                    return;
                }
            }
        }
    }
}

/// The guide around every static obstacle of `field` (grown by `margin`).
pub fn guide_for(goal: Vec2, field: &ObstacleField, margin: f64) -> GuideMap {
    GuideMap::new(goal, guide_circles(field, margin))
}

fn guide_circles(field: &ObstacleField, margin: f64) -> Vec<Circle> {
    field
        .obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| Circle {
            center: o.center,
            radius: o.radius + margin,
        })
        .collect()
}

/// The guides windows built for themselves (no remembered map given),
/// shared by every caller in the process.
pub static WINDOW_GUIDES: GuideCache = GuideCache::new(16, 2000);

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
    pub error: PlanError,
    pub stats: ScpStats,
    pub starts_tried: usize,
    pub obstacles_in_view: usize,
}

impl From<PlanError> for WindowFailure {
    fn from(error: PlanError) -> Self {
        WindowFailure {
            error,
            stats: ScpStats::default(),
            starts_tried: 0,
            obstacles_in_view: 0,
        }
    }
}

/// `plan_window`, keeping the effort of a failed search.
pub fn plan_window_accounted(req: &WindowRequest) -> Result<WindowPlan, WindowFailure> {
    let began = Instant::now();
    let config = req.config;
    config.validate()?;
    req.state.validate()?;
    require_finite_point("goal", &req.goal)?;
    req.field.validate()?;
    if let Some(id) = req.field.covering(req.state.position, req.state.time) {
        return Err(invalid("state.position", format!("lies inside {}", id.field())).into());
    }
    if let Some(id) = req.field.covering(req.goal, req.state.time) {
        if req.field.obstacles[req.field.ids.iter().position(|x| *x == id).unwrap_or(0)].is_static()
        {
            return Err(invalid("goal", format!("lies inside {}", id.field())).into());
        }
    }
    let limits = config.limits;
    let dt = limits.segment_time;
    let m = config.segments_per_window;
    let view = req.field.in_view(
        req.state.position,
        req.state.time,
        (m + config.viability_tail) as f64 * dt,
        config.field_of_view(),
        config.safety_margin,
    );
    let cost = config.cost();
    let start_tangent = req.state.velocity.map(|v| v * (0.5 * dt));
    let own_guide;
    let mut warnings = Vec::new();
    let guide = match (config.guidance, req.guide) {
        (Guidance::Paper, _) => None,
        (Guidance::ShortestPath, Some(g)) => Some(g),
        (Guidance::ShortestPath, None) => {
            // At most half of what is left of the budget, so that a map too
            // large to route in time still leaves time for the window.
            let half = req.deadline.map(|d| {
                let now = Instant::now();
                now + d.saturating_duration_since(now) / 2
            });
            own_guide = WINDOW_GUIDES.get_or_build(
                req.goal,
                guide_circles(req.field, config.safety_margin),
                half,
            );
            if own_guide.is_none() {
                warnings.push(format!(
                    "guidance: the shortest-path guide over {} static obstacles could not be built within half the time budget; this window scores the way to the goal by the straight line (guidance \"paper\")",
                    req.field.obstacles.iter().filter(|o| o.is_static()).count()
                ));
            }
            own_guide.as_deref()
        }
    };
    let base = WindowProblem {
        start: req.state.position,
        start_tangent,
        start_time: req.state.time,
        segments: m,
        tail: config.viability_tail,
        goal: req.goal,
        terminal: false,
        short_last: false,
        obstacles: &view.obstacles,
        guide,
        limits,
        cost,
        settings: config.scp,
        loiter_radius: config.room_to_hold.then(|| limits.loiter_radius()),
    };
    // The arrival test uses the way round, not the straight line, so a goal
    // behind a wall is not tried as a terminal window.
    let distance = base
        .to_go(req.state.position)
        .distance_from(req.state.position);

    let mut search = Search {
        deadline: req.deadline,
        loiter: limits.loiter_radius(),
        best: None,
        reports: Vec::new(),
        stats: ScpStats::default(),
        deadline_reached: false,
    };
    let lazy = config.start_policy == StartPolicy::FirstFeasible;

    // Arrival: when the goal is within reach, plan k ≤ m segments that end
    // exactly at it, each within [ℓ_min, ℓ_max]; the shortest-time k first.
    if distance <= m as f64 * limits.max_length {
        let k_lo = ((distance / limits.max_length).ceil() as usize).max(1);
        let k_hi = (k_lo + 1).min(m);
        for short_last in [false, true] {
            // The shorter last segment is only a fallback when no full-length
            // arrival exists and the goal is closer than ℓ_min.
            if short_last && (search.best.is_some() || distance >= limits.min_length) {
                break;
            }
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
                    ..base.clone()
                };
                // Arrival windows are cheap to get right: stop at the first
                // feasible start for each segment count.
                let mut starts = guesses(&problem, config, req.warm_start);
                warm_start_yields_to(StartKind::GoalDirected, &problem, &mut starts);
                search.solve(&problem, starts, true, config.room_to_hold);
                if search.best.is_some() && (lazy || config.objective == Objective::Time) {
                    break;
                }
            }
        }
    }
    let unsettled = |b: &Option<Best>| b.as_ref().is_none_or(|b| !b.safe);
    if unsettled(&search.best) && !search.deadline_reached {
        // With a tail, a plan that can go on is sought first. If there is
        // none and the caller has a previous plan to fly on along (the warm
        // start), the window fails so that it keeps to that plan, which could
        // go on: on the benchmark, taking a plan without the tail there
        // instead led into more dead ends (6 more failed missions of 300).
        // Without one, a plan without the tail beats none, and says so.
        let can_fly_on = req.warm_start.is_some_and(|w| !w.is_empty());
        let mut tails = vec![base.tail];
        if base.tail > 0 && !can_fly_on {
            tails.push(0);
        }
        for tail in tails {
            if search.best.is_some() || search.deadline_reached {
                break;
            }
            let problem = WindowProblem {
                tail,
                ..base.clone()
            };
            let mut starts = guesses(&problem, config, req.warm_start);
            warm_start_yields_to(StartKind::Guide, &problem, &mut starts);
            search.solve(&problem, starts, lazy, config.room_to_hold);
            // The fan is a rescue for feasibility only: sought for room to
            // hold as well, its wide guesses buy safe ends with long detours.
            if search.best.is_none() && !search.deadline_reached {
                // Many extra starts, each given fewer iterations: a rescue
                // that needs more is rarely found by a fan guess anyway.
                let fan = WindowProblem {
                    settings: ScpSettings {
                        max_iterations: base.settings.max_iterations.min(12),
                        ..base.settings
                    },
                    ..problem
                };
                search.solve(&fan, fan_guesses(&fan, config), true, config.room_to_hold);
            }
            if tail < base.tail && search.best.is_some() {
                warnings.push(format!(
                    "viability_tail: no plan that can go on for {} more segment(s) was found; this one may lead where no later window can",
                    base.tail
                ));
            }
        }
    }
    let Search {
        best,
        reports,
        stats,
        deadline_reached,
        ..
    } = search;
    let Some(best) = best else {
        let reason = if deadline_reached {
            "the time budget ran out before any start reached a feasible plan".to_string()
        } else {
            format!(
                "none of {} starting guesses converged to a plan that clears the {} obstacles in view within the flight limits",
                reports.len(),
                view.len()
            )
        };
        let error = if deadline_reached {
            PlanError::Solver { reason }
        } else {
            PlanError::Infeasible { reason }
        };
        return Err(WindowFailure {
            error,
            stats,
            starts_tried: reports.len(),
            obstacles_in_view: view.len(),
        });
    };
    let mut segments: Vec<Segment> = best
        .curves
        .iter()
        .enumerate()
        .map(|(i, c)| Segment {
            curve: *c,
            start_time: req.state.time + i as f64 * dt,
            duration: dt,
        })
        .collect();
    let tail = segments.split_off(best.planned);
    Ok(WindowPlan {
        segments,
        tail,
        reaches_goal: best.terminal,
        short_last: best.short_last,
        room_to_hold: best.holds,
        objective_value: best.objective,
        winning_start: best.kind,
        starts: reports,
        stats,
        min_clearance: best.min_clearance,
        obstacles_in_view: view.len(),
        deadline_reached,
        guidance: if guide.is_some() {
            Guidance::ShortestPath
        } else {
            Guidance::Paper
        },
        warnings,
        wall_time_ms: began.elapsed().as_secs_f64() * 1e3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Obstacle;

    /// Straight chains of 12 m segments from the origin along `heading`.
    fn straight(problem: &WindowProblem, heading: f64) -> Vec<f64> {
        let d = unit(heading) * 12.0;
        let curves: Vec<QuadBezier> = (0..problem.total_segments())
            .map(|i| {
                let p0 = d * i as f64;
                QuadBezier::new(p0, p0 + d * 0.5, p0 + d)
            })
            .collect();
        problem.decision_vector(&curves)
    }

    #[test]
    fn arriving_guesses_are_laid_out_for_the_distance_left() {
        // At 15 m/s, 31 m from the goal, the time objective's cruise (near
        // ℓ_max) would lay 44 m of guess toward a goal 31 m away; the
        // arriving window's guesses split the distance instead, so the
        // straight one already meets every limit.
        let config = PlannerConfig {
            objective: Objective::Time,
            ..PlannerConfig::default()
        };
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(7.5, 0.0)),
            Vec2::new(31.0, 0.0),
            3,
            true,
            &[],
        );
        let (_, z) = guesses(&problem, &config, None)
            .into_iter()
            .find(|(kind, _)| *kind == StartKind::GoalDirected)
            .expect("a goal-directed guess");
        let verdict = problem.verify(&problem.curves(&z));
        assert!(verdict.is_feasible(), "{:?}", verdict.violations);
    }

    #[test]
    fn the_tightest_turn_meets_the_turn_radius_exactly() {
        for (half_leg, radius) in [(6.0, 5.0), (5.0, 5.0), (10.0, 3.0), (4.0, 20.0)] {
            let theta = tightest_turn(half_leg, radius);
            let p1 = Vec2::new(half_leg, 0.0);
            let c = QuadBezier::new(Vec2::zeros(), p1, p1 + unit(theta) * half_leg);
            assert!(
                (c.max_curvature() * radius - 1.0).abs() < 1e-6,
                "legs {half_leg}, radius {radius}: θ {theta}, κ·r {}",
                c.max_curvature() * radius
            );
        }
    }

    #[test]
    fn turn_back_guesses_reverse_the_heading_to_either_side() {
        let config = PlannerConfig::default();
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(7.5, 0.0)),
            Vec2::new(100.0, 0.0),
            3,
            false,
            &[],
        );
        let guesses = turn_back_guesses(&problem, &config);
        assert_eq!(guesses.len(), 8);
        let mut sides = (0, 0);
        for (kind, z) in &guesses {
            let StartKind::TurnBack(rate) = *kind else {
                panic!("{kind:?} is not a turn-back guess");
            };
            if rate > 0.0 {
                sides.0 += 1;
            } else {
                sides.1 += 1;
            }
            let curves = problem.curves(z);
            assert!(curves.windows(2).all(|w| (w[0].derivative(1.0).normalize()
                - w[1].derivative(0.0).normalize())
            .norm()
                < 1e-9));
            // Net turn in the guess's direction, segment by segment.
            let turns: Vec<f64> = curves
                .iter()
                .map(|c| {
                    wrap(angle_of(&c.derivative(1.0)) - angle_of(&c.derivative(0.0)))
                        * rate.signum()
                })
                .collect();
            let net: f64 = turns.iter().sum();
            assert!(
                net <= std::f64::consts::PI + 1e-9,
                "{kind:?} turns {turns:?}"
            );
            if turns[0] > 0.0 {
                // No veer first: three segments at ≥ 1.3 rad reverse the heading.
                assert!(
                    (net - std::f64::consts::PI).abs() < 1e-9,
                    "{kind:?} turns {turns:?}"
                );
            }
        }
        assert_eq!(sides, (4, 4));
    }

    fn order_with_obstacle_at(center: Vec2) -> Vec<StartKind> {
        let config = PlannerConfig::default();
        let obstacles = [Obstacle::fixed(center, 3.0)];
        let problem =
            WindowProblem::for_test(&config, None, Vec2::new(100.0, 0.0), 3, false, &obstacles);
        let mut starts = vec![
            (StartKind::Previous, straight(&problem, 0.0)),
            (StartKind::Guide, straight(&problem, 0.5)),
            (StartKind::GoalDirected, straight(&problem, 0.0)),
        ];
        warm_start_yields_to(StartKind::Guide, &problem, &mut starts);
        starts.into_iter().map(|(kind, _)| kind).collect()
    }

    #[test]
    fn a_warm_start_through_an_obstacle_gives_way_to_the_clear_guide_guess() {
        // On the warm start's line: it cuts 3 m into the circle, the guide
        // guess (0.5 rad above) clears it.
        assert_eq!(
            order_with_obstacle_at(Vec2::new(20.0, 0.0)),
            [
                StartKind::Guide,
                StartKind::Previous,
                StartKind::GoalDirected
            ]
        );
        // Clear of both: the warm start keeps its place.
        assert_eq!(
            order_with_obstacle_at(Vec2::new(20.0, -10.0)),
            [
                StartKind::Previous,
                StartKind::Guide,
                StartKind::GoalDirected
            ]
        );
        // On the guide guess's line instead: no reason to change.
        assert_eq!(
            order_with_obstacle_at(unit(0.5) * 20.0),
            [
                StartKind::Previous,
                StartKind::Guide,
                StartKind::GoalDirected
            ]
        );
    }
}
