//! Sequential convex programming for one window: convexify around the current
//! iterate, solve the convex subproblem with Clarabel inside a trust region,
//! and accept or reject the step by comparing the true merit's decrease with
//! the one the model predicted.
//!
//! The decision variables are the points the chain leaves free: the end point
//! P2 of each segment (and P1 of the first one when the start velocity is
//! free). Every control point is an affine function of them (`chain`).
//!
//! Each kind of constraint is a `ConstraintKind` in a file of its own, and
//! the loop walks the list `KINDS`; the objective (`objective`) and the
//! trust region are the loop's own. The subproblem's assembly and the
//! Clarabel call are in `subproblem`.

mod chain;
mod kind;
mod objective;
mod rows;
mod subproblem;

use crate::bezier::{QuadBezier, Vec2};
use crate::check::{check_chain, check_keepouts, check_zones, Tolerance, Verdict};
use crate::guidance::{GuideMap, ToGo};
use crate::keepout::Keepout;
use crate::limits::Limits;
use crate::objectives::CostContext;
use crate::obstacles::Obstacle;
use crate::zone::NoFlyZone;
use kind::{linearized, ConstraintKind, Context, Iterate, Linearize, Tally, Trial};
use objective::ObjectiveModel;
use std::time::Instant;

/// Declares each constraint kind's module and lists the kinds in the order
/// the SCP walks them (see `kind`): a new kind is a new file and one entry
/// here.
macro_rules! constraint_kinds {
    ($($module:ident :: $kind:ident),* $(,)?) => {
        $(mod $module;)*
        const KINDS: &[Linearize] = &[$(linearized::<$module::$kind>),*];
    };
}

constraint_kinds![
    length::Length,
    turn::Turn,
    speed::Speed,
    energy_cap::EnergyCap,
    obstacles::Obstacles,
    keepouts::Keepouts,
    zones::Zones,
    holding::Holding,
    via::Via,
];

/// Tuning of the SCP loop. The margins keep a linearised optimum inside the
/// exact limits, so the exact check passes without slack.
#[derive(Debug, Clone, Copy)]
pub struct ScpSettings {
    /// de Casteljau sub-curves per segment whose hulls must clear obstacles.
    pub subcurves: usize,
    /// The same for viability-tail segments: coarser hulls are conservative,
    /// and the tail only has to show that the plan can go on.
    pub tail_subcurves: usize,
    /// Gauss–Legendre nodes of the arc-length and energy models.
    pub quadrature_nodes: usize,
    /// Cap on SCP iterations from one start, before any polishing step; a
    /// rejected step counts.
    pub max_iterations: usize,
    /// Trust radius Δ of the first iteration, m: how far each moving control
    /// point may go per axis (∞-norm).
    pub initial_trust_radius: f64,
    /// Largest Δ that accepted steps may grow it to, m.
    pub max_trust_radius: f64,
    /// Δ below which the trust region has collapsed and the run ends, m.
    pub min_trust_radius: f64,
    /// Exact-penalty weight on constraint violation (objective units per
    /// metre of violation, or per unit of relative curvature excess).
    pub penalty: f64,
    /// Obstacle pairs whose hull is farther than √2·Δ + buffer from the circle
    /// stay out of the subproblem (and are still judged exactly in the merit).
    pub screen_buffer: f64,
    /// Added to every obstacle radius in the subproblem, m, so that a
    /// linearised optimum still clears the exact check.
    pub radius_margin: f64,
    /// Kept inside ℓ_min and ℓ_max (and the speed floor) by the
    /// subproblem, m, for the same reason.
    pub length_margin: f64,
    /// The subproblem plans to r_turn·(1 + this), so that curvature stays
    /// within the exact check's 1/r_turn.
    pub turn_margin_relative: f64,
    /// Stop when the model predicts less decrease than this (scaled units).
    pub tolerance: f64,
    /// Soft preference for windows that end with room to hold: merit per
    /// metre by which the holding circle at the window's end cuts into a
    /// static obstacle. Zero turns it off.
    pub loiter_weight: f64,
    /// The same preference's weight when the window must carry a backup:
    /// there a plan whose holding circle is blocked is likely to be refused
    /// by the backup's exact check, so the SCP is steered harder.
    pub backup_weight: f64,
    /// Real-time iteration, for receding-horizon windows
    /// (`Solver::receding`): after this many accepted steps, stop at the
    /// first iterate that passes the exact check instead of running to
    /// convergence. The next window starts from this plan shifted, so the
    /// optimisation carries on across windows. Arriving windows and
    /// full-knowledge solves run to convergence. Zero never stops early.
    /// Limiting it to the warm start (fresh guesses to convergence) arrived
    /// less often in measurement.
    pub early_accept_after: usize,
    /// Give a start up when its violation has not halved over this many
    /// accepted steps: it is converging to an infeasible point, and the
    /// next start is cheaper than the remaining iterations. Zero never.
    pub stall_steps: usize,
    /// The early stop also waits until a step's predicted decrease is below
    /// this (scaled merit units). The default, ∞, settles on the first
    /// accepted iterate that passes the exact check: waiting for a small
    /// step cost the median window several more solves, while the next
    /// window carries the optimisation on anyway (`docs/speed.md` measures
    /// the effect on arrivals and objective).
    pub early_tolerance: f64,
    /// A receding window that must carry a backup takes its warm start (the
    /// previous plan shifted, one segment appended) without a solve when
    /// that already passes the exact check and has a verified backup: the
    /// zero-iteration case of real-time iteration. The next window that
    /// solves carries the optimisation on. The plan kept is no worse than
    /// the one the aircraft already flies, but it is not improved either,
    /// so a mission can settle on a longer way round than a solve would.
    pub keep_feasible_warm_start: bool,
    /// An iterate the exact check rejects, but whose violation (metres, as
    /// the merit prices it) is below this, gets one polishing step inside a
    /// trust region of `polish_trust` (see `Solver::polish`). Zero never.
    pub polish_below: f64,
    /// Largest trust radius of a polishing step, m: short, so that the
    /// model, exact at the iterate, stays accurate over the step.
    pub polish_trust: f64,
}

impl Default for ScpSettings {
    fn default() -> Self {
        ScpSettings {
            subcurves: 4,
            tail_subcurves: 2,
            quadrature_nodes: 4,
            max_iterations: 30,
            initial_trust_radius: 2.0,
            max_trust_radius: 2.0,
            min_trust_radius: 1e-4,
            penalty: 100.0,
            screen_buffer: 0.5,
            radius_margin: 1e-5,
            length_margin: 1e-6,
            turn_margin_relative: 2e-5,
            tolerance: 1e-3,
            loiter_weight: 0.5,
            backup_weight: 0.5,
            early_accept_after: 1,
            stall_steps: 3,
            early_tolerance: f64::INFINITY,
            keep_feasible_warm_start: true,
            polish_below: 1e-2,
            polish_trust: 0.05,
        }
    }
}

/// One convex-programming problem: a chain of `segments` from a fixed start.
#[derive(Debug, Clone)]
pub struct WindowProblem<'a> {
    /// P0 of the first segment, m.
    pub start: Vec2,
    /// P1 − P0 of the first segment (= v Δt / 2); `None` leaves it free.
    pub start_tangent: Option<Vec2>,
    /// Mission time at `start`, s: where the moving obstacles are.
    pub start_time: f64,
    /// Planned segments, the ones the objective scores.
    pub segments: usize,
    /// Unscored segments after the planned ones that must still be flyable:
    /// a plan is only kept if it does not end where the aircraft cannot go
    /// on (a viability tail; ignored when the window arrives).
    pub tail: usize,
    /// The mission's goal, m: the end of a terminal chain, else where the
    /// cost-to-go leads.
    pub goal: Vec2,
    /// The chain must end exactly at the goal.
    pub terminal: bool,
    /// The last segment may be shorter than ℓ_min (arrival fallback).
    pub short_last: bool,
    /// The obstacles the chain must clear (those in view), already grown by
    /// the safety margin.
    pub obstacles: &'a [Obstacle],
    /// The keep-out discs the chain must clear (other aircraft's flights,
    /// growing movers), grown by the safety margin and on the window's grid.
    pub keepouts: &'a [Keepout],
    /// The convex no-fly zones the chain must clear, their margins grown by
    /// the safety margin.
    pub zones: &'a [NoFlyZone],
    /// Shortest-path cost-to-go around the remembered static obstacles;
    /// `None` scores the rest of the way by the straight line, as the paper.
    pub guide: Option<&'a GuideMap>,
    /// The flight limits every segment, tail included, must meet.
    pub limits: Limits,
    /// The objective and what scoring it needs (aircraft, V_max, Δt).
    pub cost: CostContext,
    /// Tuning of the SCP loop for this problem.
    pub settings: ScpSettings,
    /// Radius of the holding circle the window's end should leave room for
    /// (soft, see `ScpSettings::loiter_weight`); `None` for no preference.
    pub loiter_radius: Option<f64>,
    /// When the window must carry a backup: the holding patterns and the
    /// sensed disk, so that the holding circle steered for is the backup's
    /// own and stays inside what was seen. It replaces `loiter_radius`.
    pub backup: Option<BackupSteer>,
    /// A waypoint the planned segments must pass within its acceptance
    /// radius (`via`); `None` for none.
    pub via: Option<crate::waypoint::Waypoint>,
}

/// Counters that the window and mission reports aggregate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ScpStats {
    /// SCP iterations, polishing steps included.
    pub iterations: usize,
    /// Convex subproblems handed to Clarabel.
    pub solves: usize,
    /// Steps refused by the ratio test or lost to a failed solve; each
    /// shrinks the trust region.
    pub rejected_steps: usize,
    /// Clarabel calls that could not be set up or ended neither solved nor
    /// almost solved.
    pub solver_failures: usize,
    /// Constraint rows of the largest subproblem (a maximum, not a sum).
    pub max_rows: usize,
    /// Time inside Clarabel, ms.
    pub solver_ms: f64,
    /// Interior-point iterations summed over solves.
    pub ipm_iterations: usize,
    /// Solves that reused the Clarabel solver of the subproblem before
    /// (the same rows and nonzeros), skipping its setup.
    pub reused_solvers: usize,
}

impl ScpStats {
    /// Adds another run's counters (maxima for the row count).
    pub fn absorb(&mut self, other: &ScpStats) {
        self.iterations += other.iterations;
        self.solves += other.solves;
        self.rejected_steps += other.rejected_steps;
        self.solver_failures += other.solver_failures;
        self.max_rows = self.max_rows.max(other.max_rows);
        self.solver_ms += other.solver_ms;
        self.ipm_iterations += other.ipm_iterations;
        self.reused_solvers += other.reused_solvers;
    }
}

/// The result of one run: the final iterate (polished when that passed the
/// exact check), its curves, exact objective and check, and the counters.
#[derive(Debug, Clone)]
pub struct ScpOutcome {
    /// The final decision vector: the chain's free points, x then y each.
    pub z: Vec<f64>,
    /// The chain at `z`, viability tail included.
    pub curves: Vec<QuadBezier>,
    /// Exact objective of the scored segments with the cost-to-go, in the
    /// objective's unit (m, s or J).
    pub objective: f64,
    /// The exact check of `curves`: only a feasible outcome may be flown.
    pub verdict: Verdict,
    /// This run's counters.
    pub stats: ScpStats,
}

/// `c` with control point `l`'s coordinate `axis` moved by `h`: the
/// finite-difference probe the kinds' gradient tests share.
#[cfg(test)]
pub(crate) fn perturbed(c: &QuadBezier, l: usize, axis: usize, h: f64) -> QuadBezier {
    let mut d = *c;
    d.p[l][axis] += h;
    d
}

#[cfg(test)]
impl<'a> WindowProblem<'a> {
    /// A window from the origin under `config`'s limits, cost and settings:
    /// no guide, no tail, no holding preference.
    pub(crate) fn for_test(
        config: &crate::horizon::PlannerConfig,
        start_tangent: Option<Vec2>,
        goal: Vec2,
        segments: usize,
        terminal: bool,
        obstacles: &'a [Obstacle],
    ) -> Self {
        WindowProblem {
            start: Vec2::zeros(),
            start_tangent,
            start_time: 0.0,
            segments,
            tail: 0,
            goal,
            terminal,
            short_last: false,
            obstacles,
            keepouts: &[],
            zones: &[],
            guide: None,
            limits: config.limits,
            cost: config.cost(),
            settings: config.scp,
            loiter_radius: None,
            backup: None,
            via: None,
        }
    }
}

/// What steers a window toward plans whose backup will verify.
#[derive(Debug, Clone)]
pub struct BackupSteer {
    /// The holding patterns the limits admit.
    pub patterns: crate::backup::Patterns,
    /// The disk inside which every obstacle is known.
    pub sensed: crate::backup::Sensed,
}

impl<'a> WindowProblem<'a> {
    fn free_start_tangent(&self) -> bool {
        self.start_tangent.is_none()
    }

    /// Number of free points (each contributes x and y to z).
    pub fn free_points(&self) -> usize {
        self.free_start_tangent() as usize + self.total_segments() - self.terminal as usize
    }

    /// The planned segments and the viability tail.
    pub fn total_segments(&self) -> usize {
        self.segments + if self.terminal { 0 } else { self.tail }
    }

    /// The planned part of a chain, the one the objective scores.
    pub fn scored<'c>(&self, curves: &'c [QuadBezier]) -> &'c [QuadBezier] {
        &curves[..self.segments.min(curves.len())]
    }

    fn scored_end(&self, curves: &[QuadBezier]) -> Vec2 {
        self.scored(curves).last().map_or(self.start, |c| c.p[2])
    }

    /// Segment i ends at the goal: the last planned one of a terminal
    /// window.
    fn ends_at_goal(&self, i: usize) -> bool {
        self.terminal && i + 1 == self.segments
    }

    /// Segment i may be shorter than ℓ_min and slower than the speed floor:
    /// the last one, when the window allows it (`short_last`).
    fn may_be_short(&self, i: usize) -> bool {
        self.short_last && i + 1 == self.total_segments()
    }

    /// The curves of the chain at decision vector z.
    pub fn curves(&self, z: &[f64]) -> Vec<QuadBezier> {
        let mut k = 0;
        let take = |k: &mut usize| {
            let p = Vec2::new(z[2 * *k], z[2 * *k + 1]);
            *k += 1;
            p
        };
        let mut p0 = self.start;
        let mut p1 = match self.start_tangent {
            Some(t) => self.start + t,
            None => take(&mut k),
        };
        let mut out = Vec::with_capacity(self.total_segments());
        for i in 0..self.total_segments() {
            let p2 = if self.ends_at_goal(i) {
                self.goal
            } else {
                take(&mut k)
            };
            out.push(QuadBezier::new(p0, p1, p2));
            p1 = p2 * 2.0 - p1;
            p0 = p2;
        }
        out
    }

    /// The decision vector that reproduces `curves` (their free points).
    pub fn decision_vector(&self, curves: &[QuadBezier]) -> Vec<f64> {
        let mut z = Vec::with_capacity(2 * self.free_points());
        if self.free_start_tangent() {
            z.extend([curves[0].p[1].x, curves[0].p[1].y]);
        }
        for (i, c) in curves.iter().enumerate().take(self.total_segments()) {
            if !self.ends_at_goal(i) {
                z.extend([c.p[2].x, c.p[2].y]);
            }
        }
        z
    }

    /// The cost-to-go from `x`: the guide's when there is one and it reaches
    /// the goal, else the straight line.
    pub fn to_go(&self, x: Vec2) -> ToGo {
        self.guide.and_then(|g| g.cost_to_go(x)).unwrap_or(ToGo {
            waypoint: self.goal,
            rest: 0.0,
            circle: None,
        })
    }

    /// The exact objective, in objective units, as the mission reports it.
    pub fn exact_objective(&self, curves: &[QuadBezier]) -> f64 {
        let end = self.scored_end(curves);
        let to_go = if self.terminal {
            (self.goal - end).norm()
        } else {
            self.to_go(end).distance_from(end)
        };
        self.cost.evaluate_with_to_go(self.scored(curves), to_go)
    }

    /// The exact check of a chain from this window's start.
    pub fn verify(&self, curves: &[QuadBezier]) -> Verdict {
        let tol = Tolerance::default();
        let mut verdict = check_chain(
            curves,
            self.start_time,
            &self.limits,
            self.obstacles,
            self.short_last,
            &tol,
        );
        let dt = self.limits.segment_time;
        check_keepouts(
            curves,
            self.start_time,
            dt,
            self.keepouts,
            &tol,
            &mut verdict,
        );
        check_zones(curves, self.zones, &tol, &mut verdict);
        if let Some((_, _, distance)) = via::closest_on_chain(self, curves) {
            let w = self.via.expect("a closest approach only with a waypoint");
            if distance > w.radius {
                verdict
                    .violations
                    .push(crate::check::Violation::MissedWaypoint {
                        distance: distance - w.radius,
                    });
            }
        }
        verdict
    }
}
/// Everything the subproblem and the model merit share at one iterate.
struct Linearization {
    at: Iterate,
    objective: ObjectiveModel,
    /// Each kind of `KINDS`, linearised, in the list's order.
    kinds: Vec<Box<dyn ConstraintKind>>,
}

impl Linearization {
    /// The model's violation at a trial point: segment by segment each
    /// kind's, then each kind's window rows.
    fn model_tally(&self, cx: &Context, trial: &Trial) -> Tally {
        let mut tally = Tally::default();
        for i in 0..trial.curves.len() {
            for kind in &self.kinds {
                kind.segment_model_violation(cx, trial, i, &mut tally);
            }
        }
        for kind in &self.kinds {
            kind.window_model_violation(cx, trial, &mut tally);
        }
        tally
    }

    /// The exact violation of `curves`, in the same order.
    fn tally(&self, cx: &Context, curves: &[QuadBezier]) -> Tally {
        let mut tally = Tally::default();
        for i in 0..curves.len() {
            for kind in &self.kinds {
                kind.segment_violation(cx, &self.at, curves, i, &mut tally);
            }
        }
        for kind in &self.kinds {
            kind.window_violation(cx, &self.at, curves, &mut tally);
        }
        tally
    }
}

/// A test an iterate that passes the exact check must also pass for a
/// receding run to settle on it (`Solver::settling_only_when`).
pub type WillDo<'f> = dyn Fn(&[QuadBezier]) -> bool + 'f;

/// Feasible iterates `Solver::will_do` may refuse before a run gives up.
const MAX_REFUSED_SETTLES: usize = 2;

/// The SCP of one window: built once per problem, then `run` from a start.
pub struct Solver<'p, 'a> {
    cx: Context<'p, 'a>,
    stats: ScpStats,
    receding: bool,
    /// What else the early stop asks of an iterate that passes the exact
    /// check; `None` asks nothing.
    will_do: Option<&'p WillDo<'p>>,
    /// When the current run must stop, each solve included.
    deadline: Option<Instant>,
    /// The most subproblems this run may solve (`within_solves`).
    solve_cap: usize,
    /// The last subproblem's Clarabel solver, for the next one to reuse.
    kept: Option<subproblem::KeptSolver>,
}

/// Where a run stands between iterations.
struct Search {
    z: Vec<f64>,
    curves: Vec<QuadBezier>,
    trust: f64,
    accepted: usize,
    /// The violation after each accepted step.
    violations: Vec<f64>,
    /// The exact check of the iterate the early stop accepted, reused.
    settled: Option<Verdict>,
    /// Iterates that passed the exact check but that `Solver::will_do` refused.
    refused: usize,
}

impl Search {
    /// The trust region has shrunk below `min`: no step is left to try.
    fn collapsed(&self, min: f64) -> bool {
        self.trust < min
    }
}

/// A step the ratio test accepts.
struct Step {
    z: Vec<f64>,
    curves: Vec<QuadBezier>,
    ratio: f64,
    /// Its length (∞-norm over z).
    length: f64,
    predicted: f64,
    violation: f64,
}

impl<'p, 'a> Solver<'p, 'a> {
    /// A solver for `problem`, to convergence unless made `receding`.
    pub fn new(problem: &'p WindowProblem<'a>) -> Self {
        Solver {
            cx: Context::new(problem),
            stats: ScpStats::default(),
            receding: false,
            will_do: None,
            deadline: None,
            solve_cap: usize::MAX,
            kept: None,
        }
    }

    /// The run solves at most `cap` subproblems, polishing included, and
    /// ends with the iterate it has when they run out: the window's work
    /// budget (`PlannerConfig::solve_budget`) is shared among its starts.
    pub fn within_solves(mut self, cap: usize) -> Self {
        self.solve_cap = cap;
        self
    }

    /// No solve is left to this run.
    fn out_of_solves(&self) -> bool {
        self.stats.solves >= self.solve_cap
    }

    /// The plan is one receding-horizon window, re-optimised by the next
    /// one, so the real-time-iteration stop (`ScpSettings::early_accept_after`)
    /// applies. Full-knowledge solves leave it off.
    pub fn receding(mut self) -> Self {
        self.receding = true;
        self
    }

    /// The early stop settles only on an iterate that `will_do` also
    /// accepts, such as one after which a verified backup exists: stopping
    /// at one that passes the exact check but has none would give the
    /// start up, while the next steps, steered toward room to hold, often
    /// find one.
    pub fn settling_only_when(mut self, will_do: &'p WillDo<'p>) -> Self {
        self.will_do = Some(will_do);
        self
    }

    fn linearize(&self, z: &[f64], curves: &[QuadBezier], trust: f64) -> Linearization {
        let at = Iterate::new(&self.cx, z, curves);
        Linearization {
            objective: ObjectiveModel::at(&self.cx, curves),
            kinds: KINDS.iter().map(|k| k(&self.cx, &at, trust)).collect(),
            at,
        }
    }

    /// The model's value (objective + penalty), a function of z alone.
    fn model_merit(&self, lin: &Linearization, z: &[f64], curves: &[QuadBezier]) -> f64 {
        let p = self.cx.problem;
        let scale = p.objective_scale();
        let mu = p.settings.penalty;
        let f = lin.objective.model_value(&self.cx, &lin.at, curves);
        let tally = lin.model_tally(&self.cx, &Trial::new(&lin.at, z, curves));
        f / scale + mu * tally.violation + tally.soft
    }

    /// The true merit: exact objective and exact nonlinear constraints, with
    /// obstacle pairs judged by the same half-plane rows the subproblem used.
    /// Also returns the violation part (unweighted).
    fn true_merit(&self, lin: &Linearization, curves: &[QuadBezier]) -> (f64, f64) {
        let p = self.cx.problem;
        let f = p.exact_merit_objective(curves);
        let tally = lin.tally(&self.cx, curves);
        (
            f / p.objective_scale() + p.settings.penalty * tally.violation + tally.soft,
            tally.violation,
        )
    }

    /// Constraint violation as the merit prices it: exact limits, obstacle
    /// pairs by the subproblem's half-plane rows plus exact clearance for
    /// the pairs screened out.
    fn violation(&self, lin: &Linearization, curves: &[QuadBezier]) -> f64 {
        lin.tally(&self.cx, curves).violation
    }

    /// One more step, inside a small trust region, from an iterate that the
    /// exact check rejects by a hair. The length and obstacle models carry
    /// corrections from the previous linearisation, so the step that ends
    /// the run can overshoot a limit it is pressed against by the square of
    /// its length (measured: ℓ_max exceeded by a hair, far below
    /// `polish_below`, on time-objective warm starts, each then dropped for
    /// a fresh start costing many more solves). Relinearised at the iterate itself, the
    /// model is exact there, and a step this short brings it back inside.
    fn polish(
        &mut self,
        z: &[f64],
        curves: &[QuadBezier],
    ) -> Option<(Vec<f64>, Vec<QuadBezier>, Verdict)> {
        let p = self.cx.problem;
        let (mut z, mut curves) = (z.to_vec(), curves.to_vec());
        for _ in 0..2 {
            if self.out_of_solves() {
                return None;
            }
            let lin = self.linearize(&z, &curves, p.settings.polish_trust);
            let violation = self.violation(&lin, &curves);
            if violation > p.settings.polish_below {
                return None;
            }
            // Room for the repair and little more: a longer step buys
            // objective and brings the model's error back with it.
            let trust =
                (4.0 * violation).clamp(p.settings.min_trust_radius, p.settings.polish_trust);
            self.stats.iterations += 1;
            z = self.solve_subproblem(&lin, trust)?;
            curves = p.curves(&z);
            let verdict = p.verify(&curves);
            if verdict.is_feasible() {
                return Some((z, curves, verdict));
            }
        }
        None
    }

    /// Runs SCP from `z0` until the model predicts no further decrease, the
    /// trust region collapses, the iteration cap, or `deadline`.
    pub fn run(mut self, z0: Vec<f64>, deadline: Option<Instant>) -> ScpOutcome {
        self.deadline = deadline;
        let p = self.cx.problem;
        let s = p.settings;
        let mut search = Search {
            curves: p.curves(&z0),
            z: z0,
            trust: s.initial_trust_radius,
            accepted: 0,
            violations: Vec::new(),
            settled: None,
            refused: 0,
        };
        for _ in 0..s.max_iterations {
            if deadline.is_some_and(|d| Instant::now() >= d) || self.out_of_solves() {
                break;
            }
            if !self.iterate(&mut search) {
                break;
            }
        }
        let Search {
            mut z, mut curves, ..
        } = search;
        let mut verdict = search.settled.unwrap_or_else(|| p.verify(&curves));
        if !verdict.is_feasible() && s.polish_below > 0.0 {
            if let Some((z_p, curves_p, verdict_p)) = self.polish(&z, &curves) {
                (z, curves, verdict) = (z_p, curves_p, verdict_p);
            }
        }
        ScpOutcome {
            objective: p.exact_objective(&curves),
            z,
            curves,
            verdict,
            stats: self.stats,
        }
    }

    /// One SCP iteration: linearise, solve, and accept or reject the step
    /// by the ratio of the true merit's decrease to the model's. False
    /// when the run is over.
    fn iterate(&mut self, search: &mut Search) -> bool {
        let p = self.cx.problem;
        let s = p.settings;
        self.stats.iterations += 1;
        let lin = self.linearize(&search.z, &search.curves, search.trust);
        let Some(z_new) = self.solve_subproblem(&lin, search.trust) else {
            self.stats.rejected_steps += 1;
            search.trust *= 0.25;
            return !search.collapsed(s.min_trust_radius);
        };
        let new_curves = p.curves(&z_new);
        let model_old = self.model_merit(&lin, &search.z, &search.curves);
        let model_new = self.model_merit(&lin, &z_new, &new_curves);
        let predicted = model_old - model_new;
        if predicted <= s.tolerance * 1e-3 {
            return false;
        }
        let (merit_new, violation_new) = self.true_merit(&lin, &new_curves);
        let actual = self.true_merit(&lin, &search.curves).0 - merit_new;
        let ratio = actual / predicted;
        let length = search
            .z
            .iter()
            .zip(&z_new)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if ratio >= 0.1 {
            let step = Step {
                z: z_new,
                curves: new_curves,
                ratio,
                length,
                predicted,
                violation: violation_new,
            };
            if !self.accept(search, step) {
                return false;
            }
        } else {
            self.stats.rejected_steps += 1;
            search.trust = 0.4 * length.min(search.trust);
        }
        !search.collapsed(s.min_trust_radius)
    }

    /// Takes an accepted step and adapts the trust region. False when the
    /// run is over: converged, stalled, or (receding) settled early.
    fn accept(&self, search: &mut Search, step: Step) -> bool {
        let p = self.cx.problem;
        let s = p.settings;
        search.z = step.z;
        search.curves = step.curves;
        if step.ratio > 0.75 && step.length > 0.9 * search.trust {
            search.trust = (2.0 * search.trust).min(s.max_trust_radius);
        } else if step.ratio < 0.25 {
            search.trust *= 0.5;
        }
        if step.predicted < s.tolerance {
            return false;
        }
        search.accepted += 1;
        search.violations.push(step.violation);
        let v = &search.violations;
        if s.stall_steps > 0 && v.len() > s.stall_steps {
            let now = v[v.len() - 1];
            let before = v[v.len() - 1 - s.stall_steps];
            if now > 1e-6 && now > 0.5 * before {
                return false;
            }
        }
        // An arriving window has no next window to carry on the
        // optimisation, and is small: it runs to convergence.
        if self.receding
            && s.early_accept_after > 0
            && !p.terminal
            && search.accepted >= s.early_accept_after
            && step.predicted < s.early_tolerance
        {
            let check = p.verify(&search.curves);
            if check.violations.is_empty() {
                if self.will_do.is_none_or(|ok| ok(&search.curves)) {
                    search.settled = Some(check);
                    return false;
                }
                // Steps beyond a few rarely turn a plan without a backup
                // into one with: the next start is the better bet.
                search.refused += 1;
                if search.refused > MAX_REFUSED_SETTLES {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight two-segment window flown at `length` per segment, under
    /// the paper's mean-speed limits (only the length is over).
    fn straight_window(length: f64) -> (WindowProblem<'static>, Vec<QuadBezier>) {
        let config = crate::horizon::PlannerConfig {
            limits: crate::Limits {
                instantaneous_speed_limits: false,
                ..crate::Limits::default()
            },
            ..crate::horizon::PlannerConfig::default()
        };
        let problem = WindowProblem::for_test(
            &config,
            Some(Vec2::new(0.5 * length, 0.0)),
            Vec2::new(100.0, 0.0),
            2,
            false,
            &[],
        );
        let curves = (0..2)
            .map(|i| {
                let x = i as f64 * length;
                QuadBezier::new(
                    Vec2::new(x, 0.0),
                    Vec2::new(x + 0.5 * length, 0.0),
                    Vec2::new(x + length, 0.0),
                )
            })
            .collect();
        (problem, curves)
    }

    #[test]
    fn polishing_brings_a_hair_over_length_limit_back_inside() {
        let (problem, curves) = straight_window(15.0 + 2e-5);
        assert!(!problem.verify(&curves).is_feasible());
        let z = problem.decision_vector(&curves);
        let (_, polished, verdict) = Solver::new(&problem)
            .polish(&z, &curves)
            .expect("a polishing step");
        assert!(verdict.is_feasible(), "{:?}", verdict.violations);
        assert!(problem.verify(&polished).is_feasible());
        for (a, b) in curves.iter().zip(&polished) {
            for l in 0..3 {
                assert!((a.p[l] - b.p[l]).norm() < 1e-3);
            }
        }
        // A real violation is the SCP's to fix, not the polish's.
        let (problem, curves) = straight_window(16.0);
        let z = problem.decision_vector(&curves);
        assert!(Solver::new(&problem).polish(&z, &curves).is_none());
    }

    #[test]
    fn the_early_stop_settles_only_on_an_iterate_the_caller_accepts() {
        // From a feasible guess that wanders off the goal line, the receding
        // run stops early on a feasible iterate before it has converged.
        let (problem, mut curves) = straight_window(12.0);
        curves[0].p[2].y += 2.0;
        curves[1].p[0].y += 2.0;
        curves[1].p[1].y += 4.0;
        curves[1].p[2].y += 6.0;
        let z = problem.decision_vector(&curves);
        let free = Solver::new(&problem).receding().run(z.clone(), None);
        assert!(free.verdict.is_feasible());
        let asked = std::cell::Cell::new(0);
        let accept_all = |_: &[QuadBezier]| {
            asked.set(asked.get() + 1);
            true
        };
        let same = Solver::new(&problem)
            .receding()
            .settling_only_when(&accept_all)
            .run(z.clone(), None);
        assert!(asked.get() >= 1, "the early stop asked");
        assert_eq!(same.curves, free.curves);
        assert_eq!(same.stats.iterations, free.stats.iterations);
        // Refusing every iterate, it asks again after further steps and
        // gives up after a few refusals, never settling on a refused one.
        let refused = std::cell::Cell::new(0);
        let refuse_all = |_: &[QuadBezier]| {
            refused.set(refused.get() + 1);
            false
        };
        let out = Solver::new(&problem)
            .receding()
            .settling_only_when(&refuse_all)
            .run(z, None);
        assert!(refused.get() >= 1 && refused.get() <= MAX_REFUSED_SETTLES + 1);
        assert!(out.stats.iterations >= free.stats.iterations);
    }

    #[test]
    fn a_subproblem_solved_in_the_kept_solver_gets_the_answer_a_new_solver_gives() {
        // Two trust regions give the same rows with other right-hand
        // sides: the second solve reuses the first's solver.
        let (problem, mut curves) = straight_window(12.0);
        curves[1].p[1].y += 3.0;
        curves[1].p[2].y += 6.0;
        let z = problem.decision_vector(&curves);
        let mut kept = Solver::new(&problem);
        let lin = kept.linearize(&z, &curves, 4.0);
        let wide = kept.solve_subproblem(&lin, 4.0).expect("a solve");
        let narrow = kept.solve_subproblem(&lin, 2.0).expect("a solve");
        assert_eq!(
            kept.stats.reused_solvers, 1,
            "the second solve reused the first's solver"
        );
        let mut fresh = Solver::new(&problem);
        let alone = fresh.solve_subproblem(&lin, 2.0).expect("a solve");
        assert_eq!(fresh.stats.reused_solvers, 0);
        assert_eq!(narrow, alone, "bit for bit");
        // The new data was taken in, not the old answer returned.
        let moved = |a: &[f64]| {
            a.iter()
                .zip(&z)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        assert!(moved(&narrow) <= 2.0 + 1e-6 && moved(&wide) > 2.0 + 1e-3);
    }
}
