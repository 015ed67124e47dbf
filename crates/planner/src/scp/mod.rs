//! Sequential convex programming for one window: convexify around the current
//! iterate, solve the convex subproblem with Clarabel inside a trust region,
//! and accept or reject the step by comparing the true merit's decrease with
//! the one the model predicted.
//!
//! The decision variables are the points the chain leaves free: the end point
//! P2 of each segment (and P1 of the first one when the start velocity is
//! free). Every control point is an affine function of them with the same
//! coefficient on x and y, because C1 continuity (P1_{i+1} = 2 P2_i − P1_i)
//! and P0_{i+1} = P2_i are linear and act on both coordinates alike.

use crate::bezier::{cross, sub_curve_weights, QuadBezier, Vec2};
use crate::check::{check_chain, Tolerance, Verdict};
use crate::guidance::{GuideMap, ToGo};
use crate::limits::Limits;
use crate::objectives::{energy_density_derivatives, CostContext, Objective};
use crate::obstacles::Obstacle;
use crate::quadrature::{self, Rule};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::time::Instant;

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
    pub max_iterations: usize,
    pub initial_trust_radius: f64,
    pub max_trust_radius: f64,
    pub min_trust_radius: f64,
    /// Exact-penalty weight on constraint violation (objective units per
    /// metre of violation, or per unit of relative curvature excess).
    pub penalty: f64,
    /// Obstacle pairs whose hull is farther than √2·Δ + buffer from the circle
    /// stay out of the subproblem (and are still judged exactly in the merit).
    pub screen_buffer: f64,
    pub radius_margin: f64,
    pub length_margin: f64,
    pub turn_margin_relative: f64,
    /// Stop when the model predicts less decrease than this (scaled units).
    pub tolerance: f64,
    /// Soft preference for windows that end with room to hold: merit per
    /// metre by which the holding circle at the window's end cuts into a
    /// static obstacle. Zero turns it off.
    pub loiter_weight: f64,
    /// Real-time iteration, for receding-horizon windows
    /// (`Solver::receding`): after this many accepted steps, stop at the
    /// first iterate that passes the exact check instead of running to
    /// convergence. The next window starts from this plan shifted, so the
    /// optimisation carries on across windows. Arriving windows and
    /// full-knowledge solves run to convergence. Zero never stops early.
    /// Limiting it to the warm start (fresh guesses to convergence) arrived
    /// less often in measurement: 1,369 against 1,377 of 1,380 missions.
    pub early_accept_after: usize,
    /// Give a start up when its violation has not halved over this many
    /// accepted steps: it is converging to an infeasible point, and the
    /// next start is cheaper than the remaining iterations. Zero never.
    pub stall_steps: usize,
    /// The early stop also waits until a step's predicted decrease is below
    /// this (scaled merit units): a step that still had much to gain has
    /// not settled.
    pub early_tolerance: f64,
    /// An iterate the exact check rejects, but whose violation (metres, as
    /// the merit prices it) is below this, gets one polishing step inside a
    /// trust region of `polish_trust` (see `Solver::polish`). Zero never.
    pub polish_below: f64,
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
            early_accept_after: 1,
            stall_steps: 3,
            early_tolerance: 0.1,
            polish_below: 1e-2,
            polish_trust: 0.05,
        }
    }
}

/// One convex-programming problem: a chain of `segments` from a fixed start.
#[derive(Debug, Clone)]
pub struct WindowProblem<'a> {
    pub start: Vec2,
    /// P1 − P0 of the first segment (= v Δt / 2); `None` leaves it free.
    pub start_tangent: Option<Vec2>,
    pub start_time: f64,
    pub segments: usize,
    /// Unscored segments after the planned ones that must still be flyable:
    /// a plan is only kept if it does not end where the aircraft cannot go
    /// on (a viability tail; ignored when the window arrives).
    pub tail: usize,
    pub goal: Vec2,
    /// The chain must end exactly at the goal.
    pub terminal: bool,
    /// The last segment may be shorter than ℓ_min (arrival fallback).
    pub short_last: bool,
    pub obstacles: &'a [Obstacle],
    /// Shortest-path cost-to-go around the remembered static obstacles;
    /// `None` scores the rest of the way by the straight line, as the paper.
    pub guide: Option<&'a GuideMap>,
    pub limits: Limits,
    pub cost: CostContext,
    pub settings: ScpSettings,
    /// Radius of the holding circle the window's end should leave room for
    /// (soft, see `ScpSettings::loiter_weight`); `None` for no preference.
    pub loiter_radius: Option<f64>,
}

/// Counters that the window and mission reports aggregate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ScpStats {
    pub iterations: usize,
    pub solves: usize,
    pub rejected_steps: usize,
    pub solver_failures: usize,
    pub max_rows: usize,
    /// Time inside Clarabel, ms.
    pub solver_ms: f64,
    /// Interior-point iterations summed over solves.
    pub ipm_iterations: usize,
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
    }
}

#[derive(Debug, Clone)]
pub struct ScpOutcome {
    pub z: Vec<f64>,
    pub curves: Vec<QuadBezier>,
    pub objective: f64,
    pub verdict: Verdict,
    pub stats: ScpStats,
}

/// Control point = Σ_k alpha[k] · v_k + offset, where v_k is the k-th free
/// point of the decision vector.
#[derive(Debug, Clone)]
struct AffinePoint {
    alpha: Vec<f64>,
    offset: Vec2,
}

impl AffinePoint {
    fn constant(nv: usize, p: Vec2) -> Self {
        AffinePoint {
            alpha: vec![0.0; nv],
            offset: p,
        }
    }

    fn variable(nv: usize, k: usize) -> Self {
        let mut alpha = vec![0.0; nv];
        alpha[k] = 1.0;
        AffinePoint {
            alpha,
            offset: Vec2::zeros(),
        }
    }

    fn combine(terms: &[(f64, &AffinePoint)]) -> Self {
        let nv = terms[0].1.alpha.len();
        let mut out = AffinePoint::constant(nv, Vec2::zeros());
        for (w, p) in terms {
            for (o, a) in out.alpha.iter_mut().zip(&p.alpha) {
                *o += w * a;
            }
            out.offset += p.offset * *w;
        }
        out
    }
}

/// The linear map from decision vector to every segment's control points.
#[derive(Debug, Clone)]
struct Chain {
    points: Vec<[AffinePoint; 3]>,
    nv: usize,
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
            guide: None,
            limits: config.limits,
            cost: config.cost(),
            settings: config.scp,
            loiter_radius: None,
        }
    }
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

    fn chain(&self) -> Chain {
        let nv = self.free_points();
        let mut next = 0;
        let mut points = Vec::with_capacity(self.total_segments());
        let mut p0 = AffinePoint::constant(nv, self.start);
        let mut p1 = match self.start_tangent {
            Some(t) => AffinePoint::constant(nv, self.start + t),
            None => {
                next += 1;
                AffinePoint::variable(nv, 0)
            }
        };
        for i in 0..self.total_segments() {
            let p2 = if self.terminal && i + 1 == self.segments {
                AffinePoint::constant(nv, self.goal)
            } else {
                next += 1;
                AffinePoint::variable(nv, next - 1)
            };
            let np1 = AffinePoint::combine(&[(2.0, &p2), (-1.0, &p1)]);
            points.push([p0, p1, p2.clone()]);
            p0 = p2;
            p1 = np1;
        }
        Chain { points, nv }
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
            let p2 = if self.terminal && i + 1 == self.segments {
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
            if !(self.terminal && i + 1 == self.segments) {
                z.extend([c.p[2].x, c.p[2].y]);
            }
        }
        z
    }

    fn objective_scale(&self) -> f64 {
        match self.cost.objective {
            Objective::Length => self.limits.max_length,
            Objective::Time => self.limits.segment_time,
            Objective::Energy => self.limits.max_length * self.cost.optimal_energy_per_metre,
        }
    }

    /// Weight of the tie-breaking length term of the time objective, whose
    /// planned part m·Δt is constant.
    fn time_length_weight(&self) -> f64 {
        1e-3 / self.limits.max_speed()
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

    pub fn verify(&self, curves: &[QuadBezier]) -> Verdict {
        check_chain(
            curves,
            self.start_time,
            &self.limits,
            self.obstacles,
            self.short_last,
            &Tolerance::default(),
        )
    }
}

/// Closest point of the triangle (a, b, c) to the origin; zero if inside.
fn triangle_closest_to_origin(p: &[Vec2; 3]) -> Vec2 {
    let area = cross(&(p[1] - p[0]), &(p[2] - p[0]));
    if area.abs() > 1e-12 {
        let s = area.signum();
        let inside = (0..3).all(|i| s * cross(&(p[(i + 1) % 3] - p[i]), &(-p[i])) >= 0.0);
        if inside {
            return Vec2::zeros();
        }
    }
    let mut best = p[0];
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        let d = b - a;
        let dd = d.norm_squared();
        let t = if dd > 0.0 {
            (-a.dot(&d) / dd).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = a + d * t;
        if q.norm_squared() < best.norm_squared() {
            best = q;
        }
    }
    best
}

/// A half-plane keeping one sub-curve's relative hull outside one circle:
/// normal · (Q_l(z) − C_l) ≥ radius for l = 0, 1, 2.
#[derive(Debug, Clone)]
struct HullRows {
    segment: usize,
    weights: [[f64; 3]; 3],
    offsets: [Vec2; 3],
    normal: Vec2,
    radius: f64,
}

impl HullRows {
    fn violation(&self, curves: &[QuadBezier]) -> f64 {
        let c = &curves[self.segment];
        let mut worst = 0.0f64;
        for l in 0..3 {
            let w = self.weights[l];
            let q = c.p[0] * w[0] + c.p[1] * w[1] + c.p[2] * w[2] - self.offsets[l];
            worst = worst.max(self.radius - self.normal.dot(&q));
        }
        worst
    }
}

/// A sub-curve/obstacle pair left out of the subproblem, judged exactly.
#[derive(Debug, Clone, Copy)]
struct ScreenedOut {
    segment: usize,
    u0: f64,
    u1: f64,
    obstacle: usize,
}

/// The energy model at one quadrature node: (ū, s̄, h(s̄), h'(s̄), H ≥ 0).
type EnergyNode = (Vec2, f64, f64, f64, f64);

/// Everything the subproblem and the model merit share at one iterate.
struct Linearization {
    z_bar: Vec<f64>,
    curves_bar: Vec<QuadBezier>,
    /// Curves whose control points all moved less than this (∞-norm) from
    /// `curves_bar` keep every screened-out pair clear.
    clear_move: f64,
    hulls: Vec<HullRows>,
    screened_out: Vec<ScreenedOut>,
    /// Exact length minus the model's quadrature, per segment.
    length_correction: Vec<f64>,
    /// (ℓ(z̄), ∇ℓ over z) per segment.
    length_tangent: Vec<(f64, Vec<f64>)>,
    /// (r·κ(z̄) − 1, gradient over z) per segment, at a few parameters.
    curvature: Vec<Vec<(f64, Vec<f64>)>>,
    /// Each segment's curvature restriction (none without a turn limit).
    restrictions: Vec<Option<CurvatureRestriction>>,
    /// (min_t |B'|(z̄), gradient) per segment, for the instantaneous floor.
    slowest: Vec<Option<(f64, Vec<f64>)>>,
    /// Energy model per segment and node: (ū, s̄, h, h', H).
    energy: Vec<Vec<EnergyNode>>,
    /// (segment, end) pairs whose parametric speed is capped below the
    /// efficiency cut-off (energy objective only; see `energy_speed_cap`).
    energy_caps: Vec<(usize, f64)>,
    /// The cost-to-go model: distance to the waypoint seen from the current
    /// end point, plus the guide's rest from there.
    to_go: ToGo,
    loiter: Option<LoiterModel>,
}

/// The holding circle at the window's end, linearised: its centre
/// c = P2 + side·R·J·v̂ (v = P2 − P1 of the last segment, J the quarter turn)
/// as c̄ + G (z − z̄), and the static obstacles it may come near.
struct LoiterModel {
    side: f64,
    radius: f64,
    centre: Vec2,
    /// ∂c/∂z: rows for c_x and c_y.
    gradient: [Vec<f64>; 2],
    /// (obstacle centre, obstacle radius, unit normal from it to c̄).
    near: Vec<(Vec2, f64, Vec2)>,
}

impl LoiterModel {
    fn centre_at(&self, dz: &[f64]) -> Vec2 {
        let dot = |g: &[f64]| g.iter().zip(dz).map(|(a, b)| a * b).sum::<f64>();
        self.centre + Vec2::new(dot(&self.gradient[0]), dot(&self.gradient[1]))
    }

    /// The model's intrusion: the largest half-plane violation at `dz`.
    fn model_violation(&self, dz: &[f64]) -> f64 {
        let c = self.centre_at(dz);
        self.near
            .iter()
            .map(|(o, r, n)| (self.radius + r - n.dot(&(c - o))).max(0.0))
            .fold(0.0, f64::max)
    }
}

/// The holding circle's centre on `side` of the chain's end heading.
fn loiter_centre(last: &QuadBezier, side: f64, radius: f64) -> Option<Vec2> {
    let v = last.p[2] - last.p[1];
    let n = v.norm();
    (n > 1e-9).then(|| last.p[2] + Vec2::new(-v.y, v.x) * (side * radius / n))
}

/// How far the holding circle at `centre` cuts into the static obstacles.
fn loiter_intrusion(obstacles: &[Obstacle], centre: Vec2, radius: f64) -> f64 {
    obstacles
        .iter()
        .filter(|o| o.is_static())
        .map(|o| (o.radius + radius - (o.center - centre).norm()).max(0.0))
        .fold(0.0, f64::max)
}

/// Sparse rows for Clarabel's `A x + s = b, s ∈ K`.
#[derive(Default)]
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    n: usize,
}

impl Rows {
    /// Σ coeffs·x ≤ rhs.
    fn leq(&mut self, coeffs: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        for (j, v) in coeffs {
            if v != 0.0 {
                self.i.push(self.n);
                self.j.push(j);
                self.v.push(v);
            }
        }
        self.b.push(rhs);
        self.n += 1;
        match self.cones.last_mut() {
            Some(SupportedConeT::NonnegativeConeT(k)) => *k += 1,
            _ => self.cones.push(SupportedConeT::NonnegativeConeT(1)),
        }
    }

    /// (b_0 − a_0·x, …, b_k − a_k·x) in the second-order cone.
    fn soc(&mut self, rows: Vec<(Vec<(usize, f64)>, f64)>) {
        let dim = rows.len();
        for (coeffs, rhs) in rows {
            for (j, v) in coeffs {
                if v != 0.0 {
                    self.i.push(self.n);
                    self.j.push(j);
                    self.v.push(v);
                }
            }
            self.b.push(rhs);
            self.n += 1;
        }
        self.cones.push(SupportedConeT::SecondOrderConeT(dim));
    }
}

/// dB/dt at t as weights on (P0, P1, P2).
fn derivative_weights(t: f64) -> [f64; 3] {
    [-2.0 * (1.0 - t), 2.0 * (1.0 - 2.0 * t), 2.0 * t]
}

fn length_gradient(c: &QuadBezier) -> (f64, [Vec2; 3]) {
    let rule = quadrature::accurate();
    let mut g = [Vec2::zeros(); 3];
    for (&t, &w) in rule.nodes.iter().zip(&rule.weights) {
        let d = c.derivative(t);
        let n = d.norm();
        if n > 0.0 {
            let u = d / n;
            for (gl, dw) in g.iter_mut().zip(derivative_weights(t)) {
                *gl += u * (w * dw);
            }
        }
    }
    (c.arc_length(), g)
}

/// The direction ū of the curvature restriction, the slowest point's
/// direction, and ρ̄ = min(ū·a, ū·b) ≤ min_t |w(t)|.
fn curvature_direction(c: &QuadBezier) -> (Vec2, f64) {
    let (a, b) = c.legs();
    let t = c.slowest_parameter();
    let w = (1.0 - t) * a + t * b;
    let u = if w.norm() > 1e-9 {
        w / w.norm()
    } else {
        (a + b) / (a + b).norm().max(1e-12)
    };
    (u, u.dot(&a).min(u.dot(&b)))
}

/// The curvature bound the restriction certifies: since ū·w(t) is a convex
/// combination of ū·a and ū·b, min_t |w(t)| ≥ ρ = min(ū·a, ū·b), so
/// κ_max ≤ |a×b| / (2ρ³). Infinite when ρ ≤ 0.
#[cfg(test)]
fn restricted_curvature(c: &QuadBezier, u: Vec2) -> f64 {
    let (a, b) = c.legs();
    let rho = u.dot(&a).min(u.dot(&b));
    if rho <= 1e-9 {
        return f64::INFINITY;
    }
    cross(&a, &b).abs() / (2.0 * rho.powi(3))
}

/// The curvature restriction of one segment as linearised at an iterate:
/// the direction ū, and the ρ̄ about which ρ³ is linearised (the iterate's
/// own ρ, kept away from zero at a hairpin).
#[derive(Debug, Clone, Copy)]
struct CurvatureRestriction {
    u: Vec2,
    rho: f64,
}

impl CurvatureRestriction {
    fn at(c: &QuadBezier) -> Self {
        let (u, rho) = curvature_direction(c);
        let (a, b) = c.legs();
        let scale = 0.5 * (a.norm() + b.norm());
        CurvatureRestriction {
            u,
            rho: rho.max(0.1 * scale).max(1e-6),
        }
    }

    /// r|a×b|/(2ρ̄³) − (1 + 3(ρ − ρ̄)/ρ̄), with ρ = min(ū·a, ū·b): the
    /// function whose rows (`rows`) linearise only the bilinear a×b. The
    /// tangent of the convex cube under-estimates ρ³/ρ̄³, so a curve where
    /// this is ≤ 0 has r|a×b| ≤ 2ρ³, curvature at most 1/r. The merit
    /// prices this, not the restricted curvature r|a×b|/(2ρ³) − 1 itself:
    /// the two agree at the iterate (unless ρ̄ was kept from zero), but
    /// their gradients differ away from the limit (by 3(rκ − 1)∇ρ/ρ̄),
    /// and with the curvature in the merit a hairpin's steps were all
    /// rejected, predicted decrease against actual increase, until the
    /// trust region collapsed (measured: ratio −4.8 at every radius).
    fn excess(&self, c: &QuadBezier, r: f64) -> f64 {
        let (a, b) = c.legs();
        let rho = self.u.dot(&a).min(self.u.dot(&b));
        r * cross(&a, &b).abs() / (2.0 * self.rho.powi(3)) - 1.0 - 3.0 * (rho - self.rho) / self.rho
    }

    /// The rows of `excess`, linearised at `c`, dimensionless, one per sign
    /// of a×b and per leg (the ρ of `excess` is the lesser leg's).
    fn rows(&self, c: &QuadBezier, r: f64) -> Vec<(f64, [Vec2; 3])> {
        let (a, b) = c.legs();
        let (u, rho) = (self.u, self.rho);
        let cr = cross(&a, &b);
        let k = r / (2.0 * rho.powi(3));
        // ∂(a×b)/∂a = (b_y, −b_x), ∂(a×b)/∂b = (−a_y, a_x)
        let dca = Vec2::new(b.y, -b.x);
        let dcb = Vec2::new(-a.y, a.x);
        let mut out = Vec::with_capacity(4);
        for sign in [1.0, -1.0] {
            for (leg, is_a) in [(a, true), (b, false)] {
                let value = k * sign * cr - 3.0 * (u.dot(&leg) - rho) / rho - 1.0;
                let ga = dca * (k * sign) - if is_a { u * (3.0 / rho) } else { Vec2::zeros() };
                let gb = dcb * (k * sign) - if is_a { Vec2::zeros() } else { u * (3.0 / rho) };
                out.push((value, [-ga, ga - gb, gb]));
            }
        }
        out
    }
}

impl Chain {
    /// Gradient over z of a function whose gradient over segment i's control
    /// points is `g`.
    fn pull_back(&self, i: usize, g: &[Vec2; 3]) -> Vec<f64> {
        let mut out = vec![0.0; 2 * self.nv];
        for (l, gl) in g.iter().enumerate() {
            for (k, a) in self.points[i][l].alpha.iter().enumerate() {
                out[2 * k] += a * gl.x;
                out[2 * k + 1] += a * gl.y;
            }
        }
        out
    }

    fn combo(&self, i: usize, w: [f64; 3]) -> AffinePoint {
        let p = &self.points[i];
        AffinePoint::combine(&[(w[0], &p[0]), (w[1], &p[1]), (w[2], &p[2])])
    }
}

/// The two SOC rows (b − A x) whose values are `sign`·p(z) + offset-part:
/// rows of −sign·alpha on the x and y columns, right-hand sides ±offset.
fn point_rows(p: &AffinePoint, sign: f64) -> [(Vec<(usize, f64)>, f64); 2] {
    let coeffs = |axis: usize| {
        p.alpha
            .iter()
            .enumerate()
            .map(|(m, a)| (2 * m + axis, -sign * a))
            .collect()
    };
    [
        (coeffs(0), sign * p.offset.x),
        (coeffs(1), sign * p.offset.y),
    ]
}

/// Coefficients of n·p(z) for an affine point p.
fn dot_coeffs<'p>(p: &'p AffinePoint, n: &Vec2) -> impl Iterator<Item = (usize, f64)> + 'p {
    let (nx, ny) = (n.x, n.y);
    p.alpha
        .iter()
        .enumerate()
        .flat_map(move |(k, a)| [(2 * k, a * nx), (2 * k + 1, a * ny)])
}

pub struct Solver<'p, 'a> {
    problem: &'p WindowProblem<'a>,
    chain: Chain,
    rule: Rule,
    stats: ScpStats,
    receding: bool,
}

impl<'p, 'a> Solver<'p, 'a> {
    pub fn new(problem: &'p WindowProblem<'a>) -> Self {
        Solver {
            problem,
            chain: problem.chain(),
            rule: Rule::gauss_legendre(problem.settings.quadrature_nodes),
            stats: ScpStats::default(),
            receding: false,
        }
    }

    /// The plan is one receding-horizon window, re-optimised by the next
    /// one, so the real-time-iteration stop (`ScpSettings::early_accept_after`)
    /// applies. Full-knowledge solves leave it off.
    pub fn receding(mut self) -> Self {
        self.receding = true;
        self
    }

    fn limits(&self) -> (f64, f64, f64) {
        let s = &self.problem.settings;
        let l = &self.problem.limits;
        (
            l.min_length + s.length_margin,
            l.max_length - s.length_margin,
            l.min_turn_radius * (1.0 + s.turn_margin_relative),
        )
    }

    /// Pairs farther than this cannot be reached by any step inside the
    /// trust region (see the trust-region rows), so leaving them out of the
    /// subproblem loses nothing.
    fn screen_radius(&self, trust: f64) -> f64 {
        std::f64::consts::SQRT_2 * trust + self.problem.settings.screen_buffer
    }

    fn linearize(&self, z: &[f64], curves: &[QuadBezier], trust: f64) -> Linearization {
        let p = self.problem;
        let dt = p.limits.segment_time;
        let (_, _, r_turn) = self.limits();
        let screen = self.screen_radius(trust);
        let mut hulls = Vec::new();
        let mut screened_out = Vec::new();
        for (i, c) in curves.iter().enumerate() {
            let k = if i < p.segments {
                p.settings.subcurves
            } else {
                p.settings.tail_subcurves.max(1)
            };
            let t0 = p.start_time + i as f64 * dt;
            for (j, o) in p.obstacles.iter().enumerate() {
                let radius = o.radius + p.settings.radius_margin;
                let rel = o.relative_curve(c, t0, dt);
                let centres = [
                    o.position(t0),
                    o.position(t0 + 0.5 * dt),
                    o.position(t0 + dt),
                ];
                for s in 0..k {
                    let (u0, u1) = (s as f64 / k as f64, (s + 1) as f64 / k as f64);
                    let sub = rel.sub_curve(u0, u1);
                    let closest = triangle_closest_to_origin(&sub.p);
                    let dist = closest.norm();
                    if dist - radius > screen {
                        screened_out.push(ScreenedOut {
                            segment: i,
                            u0,
                            u1,
                            obstacle: j,
                        });
                        continue;
                    }
                    let normal = if dist > 1e-9 {
                        closest / dist
                    } else {
                        let (d, t) = sub.closest_to_origin();
                        if d > 1e-9 {
                            sub.point(t) / d
                        } else {
                            let tan = sub.derivative(t);
                            let tn = tan.norm().max(1e-12);
                            Vec2::new(-tan.y, tan.x) / tn
                        }
                    };
                    let weights = sub_curve_weights(u0, u1);
                    let offsets =
                        weights.map(|w| centres[0] * w[0] + centres[1] * w[1] + centres[2] * w[2]);
                    hulls.push(HullRows {
                        segment: i,
                        weights,
                        offsets,
                        normal,
                        radius,
                    });
                }
            }
        }
        let mut length_correction = Vec::new();
        let mut length_tangent = Vec::new();
        let mut curvature = Vec::new();
        let mut restrictions = Vec::new();
        let mut slowest = Vec::new();
        let mut energy = Vec::new();
        let mut energy_caps = Vec::new();
        for (i, c) in curves.iter().enumerate() {
            let (len, g) = length_gradient(c);
            let model: f64 = self.rule.integrate(|t| c.derivative(t).norm());
            length_correction.push(len - model);
            length_tangent.push((len, self.chain.pull_back(i, &g)));
            let mut rows = Vec::new();
            let mut direction = None;
            if r_turn > 0.0 {
                let restriction = CurvatureRestriction::at(c);
                direction = Some(restriction);
                for g in restriction.rows(c, r_turn) {
                    rows.push((g.0, self.chain.pull_back(i, &g.1)));
                }
            }
            restrictions.push(direction);
            curvature.push(rows);
            slowest.push(if p.limits.instantaneous_speed_limits {
                let t = c.slowest_parameter();
                let d = c.derivative(t);
                let n = d.norm().max(1e-12);
                let u = d / n;
                let dw = derivative_weights(t);
                let g = [u * dw[0], u * dw[1], u * dw[2]];
                Some((n, self.chain.pull_back(i, &g)))
            } else {
                None
            });
            if p.cost.objective == Objective::Energy {
                let nodes = self
                    .rule
                    .nodes
                    .iter()
                    .map(|&t| {
                        let d = c.derivative(t);
                        let s = d.norm().max(1e-9);
                        let (h, h1, h2) = energy_density_derivatives(&p.cost.aircraft, s, dt);
                        // Convexify: keep curvature positive, at least a small
                        // fraction of the secant scale so steps stay bounded.
                        let hmin = 1e-3 * h / (s * s);
                        (d / s, s, h, h1, h2.max(hmin))
                    })
                    .collect();
                energy.push(nodes);
                // |B'| is convex in t, so its maximum over the segment is at
                // an end: capping both ends caps the whole segment, exactly.
                // An end gets its cap when the step could carry it there:
                // B'(1) = 2(P2 − P1), and each point moves at most √2·Δ.
                let reach = 4.0 * std::f64::consts::SQRT_2 * trust;
                for t in [0.0, 1.0] {
                    if i < p.scored(curves).len()
                        && c.derivative(t).norm() + reach >= self.energy_speed_cap()
                    {
                        energy_caps.push((i, t));
                    }
                }
            }
        }
        Linearization {
            z_bar: z.to_vec(),
            curves_bar: curves.to_vec(),
            // A hull vertex moves at most √2 times as far as the control
            // points, and a pair was screened out beyond √2·Δ + buffer.
            clear_move: trust + p.settings.screen_buffer / std::f64::consts::SQRT_2,
            hulls,
            screened_out,
            length_correction,
            length_tangent,
            curvature,
            restrictions,
            slowest,
            energy,
            energy_caps,
            to_go: p.to_go(p.scored_end(curves)),
            loiter: self.loiter_model(curves, trust),
        }
    }

    fn loiter_model(&self, curves: &[QuadBezier], trust: f64) -> Option<LoiterModel> {
        let p = self.problem;
        let radius = p.loiter_radius.filter(|_| p.settings.loiter_weight > 0.0)?;
        let last = p.scored(curves).last()?;
        // The side with less intrusion now is the one to keep clear.
        let (side, centre) = [1.0, -1.0]
            .into_iter()
            .filter_map(|side| loiter_centre(last, side, radius).map(|c| (side, c)))
            .min_by(|a, b| {
                loiter_intrusion(p.obstacles, a.1, radius).total_cmp(&loiter_intrusion(
                    p.obstacles,
                    b.1,
                    radius,
                ))
            })?;
        let v = last.p[2] - last.p[1];
        let n = v.norm();
        let u = v / n;
        // d(J v̂)/dv = J (I − v̂ v̂ᵀ) / |v|, J = [[0, −1], [1, 0]].
        let m = nalgebra::Matrix2::new(0.0, -1.0, 1.0, 0.0)
            * (nalgebra::Matrix2::identity() - u * u.transpose())
            * (side * radius / n);
        let a2 = nalgebra::Matrix2::identity() + m;
        let a1 = -m;
        let seg = p.scored(curves).len() - 1;
        let (p1, p2) = (&self.chain.points[seg][1], &self.chain.points[seg][2]);
        let nz = 2 * self.chain.nv;
        let mut gradient = [vec![0.0; nz], vec![0.0; nz]];
        for k in 0..self.chain.nv {
            let block = a2 * p2.alpha[k] + a1 * p1.alpha[k];
            for (row, g) in gradient.iter_mut().enumerate() {
                g[2 * k] = block[(row, 0)];
                g[2 * k + 1] = block[(row, 1)];
            }
        }
        // Each free point moves at most √2·Δ, the leg v by twice that.
        let reach = std::f64::consts::SQRT_2 * trust * (1.0 + 2.0 * radius / n) + 1.0;
        let near = p
            .obstacles
            .iter()
            .filter(|o| o.is_static())
            .filter_map(|o| {
                let d = centre - o.center;
                let dist = d.norm();
                (dist - o.radius - radius <= reach && dist > 1e-9)
                    .then(|| (o.center, o.radius, d / dist))
            })
            .collect();
        Some(LoiterModel {
            side,
            radius,
            centre,
            gradient,
            near,
        })
    }

    /// The model's value (objective + penalty), a function of z alone.
    fn model_merit(&self, lin: &Linearization, z: &[f64], curves: &[QuadBezier]) -> f64 {
        let p = self.problem;
        let (lmin, lmax, _) = self.limits();
        let scale = self.objective_scale();
        let mu = p.settings.penalty;
        let dz: Vec<f64> = z.iter().zip(&lin.z_bar).map(|(a, b)| a - b).collect();
        let lin_at = |g: &[f64]| g.iter().zip(&dz).map(|(a, b)| a * b).sum::<f64>();
        let mut f = 0.0;
        let mut viol = 0.0;
        let model_len: Vec<f64> = curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                self.rule.integrate(|t| c.derivative(t).norm()) + lin.length_correction[i]
            })
            .collect();
        let end = p.scored_end(curves);
        let to_go = if p.terminal {
            0.0
        } else {
            lin.to_go.distance_from(end)
        };
        let scored_len = model_len[..p.scored(curves).len()].iter().sum::<f64>();
        match p.cost.objective {
            Objective::Length => f += scored_len + to_go,
            Objective::Time => {
                f += to_go / p.limits.max_speed() + self.problem.time_length_weight() * scored_len
            }
            Objective::Energy => {
                for (i, c) in p.scored(curves).iter().enumerate() {
                    for ((&t, &w), &(u, s, h, h1, h2)) in self
                        .rule
                        .nodes
                        .iter()
                        .zip(&self.rule.weights)
                        .zip(&lin.energy[i])
                    {
                        let d = u.dot(&c.derivative(t)) - s;
                        f += w * (h + h1 * d + 0.5 * h2 * d * d);
                    }
                }
                f += to_go * p.cost.optimal_energy_per_metre;
            }
        }
        for (i, len) in model_len.iter().enumerate() {
            viol += (len - lmax).max(0.0);
            let short_ok = p.short_last && i + 1 == curves.len();
            if !short_ok {
                let (l0, g) = &lin.length_tangent[i];
                viol += (lmin - (l0 + lin_at(g))).max(0.0);
            }
            viol += lin.curvature[i]
                .iter()
                .map(|(v, g)| (v + lin_at(g)).max(0.0))
                .fold(0.0, f64::max);
            viol += self.speed_violation_model(lin, i, curves, &lin_at);
        }
        for &(i, t) in &lin.energy_caps {
            viol += (curves[i].derivative(t).norm() - self.energy_speed_cap()).max(0.0);
        }
        for h in &lin.hulls {
            viol += h.violation(curves);
        }
        viol += self.screened_out_violation(lin, curves);
        let loiter = lin
            .loiter
            .as_ref()
            .map_or(0.0, |l| l.model_violation(&dz) * p.settings.loiter_weight);
        f / scale + mu * viol + loiter
    }

    fn speed_violation_model(
        &self,
        lin: &Linearization,
        i: usize,
        curves: &[QuadBezier],
        lin_at: &dyn Fn(&[f64]) -> f64,
    ) -> f64 {
        let p = self.problem;
        if !p.limits.instantaneous_speed_limits {
            return 0.0;
        }
        let dt = p.limits.segment_time;
        let c = &curves[i];
        let vmax = p.limits.max_length - p.settings.length_margin;
        let mut v =
            (c.derivative(0.0).norm() - vmax).max(0.0) + (c.derivative(1.0).norm() - vmax).max(0.0);
        let short_ok = p.short_last && i + 1 == curves.len();
        if let (Some((s0, g)), false) = (&lin.slowest[i], short_ok) {
            v += (p.limits.min_speed() * dt + p.settings.length_margin - (s0 + lin_at(g))).max(0.0);
        }
        v
    }

    fn screened_out_violation(&self, lin: &Linearization, curves: &[QuadBezier]) -> f64 {
        let p = self.problem;
        let dt = p.limits.segment_time;
        // Steps inside the trust region cannot reach a screened-out pair, so
        // only a step the solver let out of it (or none at all) is checked
        // pair by pair; this was 12% of a window's time when done always.
        let moved = curves
            .iter()
            .zip(&lin.curves_bar)
            .flat_map(|(c, b)| (0..3).map(move |l| (c.p[l] - b.p[l]).amax()))
            .fold(0.0, f64::max);
        if moved < lin.clear_move {
            return 0.0;
        }
        lin.screened_out
            .iter()
            .map(|s| {
                let o = &p.obstacles[s.obstacle];
                let t0 = p.start_time + s.segment as f64 * dt;
                let sub = o
                    .relative_curve(&curves[s.segment], t0, dt)
                    .sub_curve(s.u0, s.u1);
                let radius = o.radius + p.settings.radius_margin;
                // The curve lies in its hull: a hull clear of the circle
                // settles it without the exact closest approach.
                if triangle_closest_to_origin(&sub.p).norm() >= radius {
                    return 0.0;
                }
                (radius - sub.closest_to_origin().0).max(0.0)
            })
            .sum()
    }

    /// The true merit: exact objective and exact nonlinear constraints, with
    /// obstacle pairs judged by the same half-plane rows the subproblem used.
    /// Also returns the violation part (unweighted).
    fn true_merit(&self, lin: &Linearization, curves: &[QuadBezier]) -> (f64, f64) {
        let p = self.problem;
        let mut f = p.exact_objective(curves);
        if p.cost.objective == Objective::Time {
            f += p.time_length_weight()
                * p.scored(curves).iter().map(|c| c.arc_length()).sum::<f64>();
        }
        let loiter = lin.loiter.as_ref().map_or(0.0, |l| {
            p.scored(curves)
                .last()
                .and_then(|last| loiter_centre(last, l.side, l.radius))
                .map_or(0.0, |c| loiter_intrusion(p.obstacles, c, l.radius))
                * p.settings.loiter_weight
        });
        let violation = self.violation(lin, curves);
        (
            f / self.objective_scale() + p.settings.penalty * violation + loiter,
            violation,
        )
    }

    /// Constraint violation as the merit prices it: exact limits, obstacle
    /// pairs by the subproblem's half-plane rows plus exact clearance for
    /// the pairs screened out.
    fn violation(&self, lin: &Linearization, curves: &[QuadBezier]) -> f64 {
        let p = self.problem;
        let (lmin, lmax, r_turn) = self.limits();
        let mut viol = 0.0;
        let dt = p.limits.segment_time;
        for (i, c) in curves.iter().enumerate() {
            let len = c.arc_length();
            viol += (len - lmax).max(0.0);
            let short_ok = p.short_last && i + 1 == curves.len();
            if !short_ok {
                viol += (lmin - len).max(0.0);
            }
            if let Some(restriction) = lin.restrictions[i] {
                viol += restriction.excess(c, r_turn).max(0.0);
            }
            if p.limits.instantaneous_speed_limits {
                let vmax = p.limits.max_length - p.settings.length_margin;
                viol += (c.derivative(0.0).norm() - vmax).max(0.0)
                    + (c.derivative(1.0).norm() - vmax).max(0.0);
                if !short_ok {
                    let slow = c.derivative(c.slowest_parameter()).norm();
                    viol += (p.limits.min_speed() * dt + p.settings.length_margin - slow).max(0.0);
                }
            }
        }
        for h in &lin.hulls {
            viol += h.violation(curves);
        }
        viol + self.screened_out_violation(lin, curves)
    }

    fn objective_scale(&self) -> f64 {
        self.problem.objective_scale()
    }

    /// Parametric speed |B'| just below the propulsive efficiency's cut-off,
    /// where the energy per metre grows without bound. The quadrature nodes
    /// of the energy model are interior, so without this an end of a segment
    /// can cross the cut-off unseen (measured: 21 m/s, 5e5 J, on a last
    /// segment).
    fn energy_speed_cap(&self) -> f64 {
        0.99 * crate::aircraft::Aircraft::EFFICIENCY_CUTOFF_SPEED * self.problem.limits.segment_time
    }

    /// Assemble and solve the convex subproblem; returns the new z.
    fn solve_subproblem(
        &mut self,
        lin: &Linearization,
        curves: &[QuadBezier],
        trust: f64,
    ) -> Option<Vec<f64>> {
        let p = self.problem;
        let nz = 2 * self.chain.nv;
        let nseg = curves.len();
        let nscored = p.scored(curves).len();
        let g = self.rule.nodes.len();
        let (lmin, lmax, _) = self.limits();
        let scale = self.objective_scale();
        let mu = p.settings.penalty;
        let dt = p.limits.segment_time;
        // Variable layout: z | s (speed epigraphs) | ℓ_f | slacks.
        let s_base = nz;
        let lf = if p.terminal {
            None
        } else {
            Some(s_base + nseg * g)
        };
        let mut next_var = s_base + nseg * g + lf.is_some() as usize;
        let mut slack = || {
            next_var += 1;
            next_var - 1
        };
        let mut rows = Rows::default();
        let mut q: Vec<(usize, f64)> = Vec::new();
        let mut pm: Vec<(usize, usize, f64)> = Vec::new();
        let mut slacks = Vec::new();

        // Trust region on every control point that moves (∞-norm), so that
        // each hull vertex, a convex combination of them, moves at most √2·Δ
        // and screening by distance is exact.
        for (i, c) in curves.iter().enumerate() {
            for l in 1..3 {
                let pt = &self.chain.points[i][l];
                if pt.alpha.iter().all(|a| *a == 0.0) {
                    continue;
                }
                for (axis, now) in [(0usize, c.p[l].x), (1, c.p[l].y)] {
                    let coeffs: Vec<(usize, f64)> = pt
                        .alpha
                        .iter()
                        .enumerate()
                        .map(|(k, a)| (2 * k + axis, *a))
                        .collect();
                    let off = if axis == 0 { pt.offset.x } else { pt.offset.y };
                    rows.leq(coeffs.iter().copied(), now - off + trust);
                    rows.leq(coeffs.iter().map(|(j, a)| (*j, -a)), -(now - off) + trust);
                }
            }
        }
        // Speed epigraphs s_ik ≥ |B'_i(t_k)| and the length upper bound.
        for (i, curve) in curves.iter().enumerate() {
            for (k, &t) in self.rule.nodes.iter().enumerate() {
                let d = self.chain.combo(i, derivative_weights(t));
                let sv = s_base + i * g + k;
                let [rx, ry] = point_rows(&d, 1.0);
                rows.soc(vec![(vec![(sv, -1.0)], 0.0), rx, ry]);
            }
            // As with the obstacle rows below, a row the iterate satisfies
            // needs no slack: the iterate keeps the subproblem feasible.
            let model_len =
                self.rule.integrate(|t| curve.derivative(t).norm()) + lin.length_correction[i];
            let sl = (model_len - lmax > 1e-9).then(&mut slack);
            slacks.extend(sl);
            let mut coeffs: Vec<(usize, f64)> = (0..g)
                .map(|k| (s_base + i * g + k, self.rule.weights[k]))
                .collect();
            coeffs.extend(sl.map(|sl| (sl, -1.0)));
            rows.leq(coeffs, lmax - lin.length_correction[i]);
            // ℓ ≥ ℓ_min by the tangent of the convex arc length (conservative).
            if !(p.short_last && i + 1 == nseg) {
                let (l0, gr) = &lin.length_tangent[i];
                let sl = (lmin - l0 > 1e-9).then(&mut slack);
                slacks.extend(sl);
                let gz: f64 = gr.iter().zip(&lin.z_bar).map(|(a, b)| a * b).sum();
                let mut c: Vec<(usize, f64)> =
                    gr.iter().enumerate().map(|(j, v)| (j, -v)).collect();
                c.extend(sl.map(|sl| (sl, -1.0)));
                rows.leq(c, l0 - gz - lmin);
            }
            let bent = lin.curvature[i].iter().any(|(v, _)| *v > 1e-9);
            let sl = bent.then(&mut slack);
            slacks.extend(sl);
            for (v, gr) in &lin.curvature[i] {
                let gz: f64 = gr.iter().zip(&lin.z_bar).map(|(a, b)| a * b).sum();
                let mut c: Vec<(usize, f64)> =
                    gr.iter().enumerate().map(|(j, v)| (j, *v)).collect();
                c.extend(sl.map(|sl| (sl, -1.0)));
                rows.leq(c, -v + gz);
            }
            if p.limits.instantaneous_speed_limits {
                let vmax = p.limits.max_length - p.settings.length_margin;
                for t in [0.0, 1.0] {
                    let d = self.chain.combo(i, derivative_weights(t));
                    let sl = slack();
                    slacks.push(sl);
                    let [rx, ry] = point_rows(&d, 1.0);
                    rows.soc(vec![(vec![(sl, -1.0)], vmax), rx, ry]);
                }
                if let (Some((s0, gr)), false) = (&lin.slowest[i], p.short_last && i + 1 == nseg) {
                    let sl = slack();
                    slacks.push(sl);
                    let gz: f64 = gr.iter().zip(&lin.z_bar).map(|(a, b)| a * b).sum();
                    let mut c: Vec<(usize, f64)> =
                        gr.iter().enumerate().map(|(j, v)| (j, -v)).collect();
                    c.push((sl, -1.0));
                    rows.leq(
                        c,
                        s0 - gz - p.limits.min_speed() * dt - p.settings.length_margin,
                    );
                }
            }
        }
        for &(i, t) in &lin.energy_caps {
            let d = self.chain.combo(i, derivative_weights(t));
            let sl = slack();
            slacks.push(sl);
            let [rx, ry] = point_rows(&d, 1.0);
            rows.soc(vec![(vec![(sl, -1.0)], self.energy_speed_cap()), rx, ry]);
        }
        // Obstacle half-planes. A pair the iterate already satisfies stays
        // satisfied (the iterate itself is a feasible point of the
        // subproblem), so only violated pairs need a slack: far fewer
        // variables once the iterate is clear.
        for h in &lin.hulls {
            let sl = (h.violation(curves) > 1e-9).then(&mut slack);
            if let Some(sl) = sl {
                slacks.push(sl);
            }
            for l in 0..3 {
                let q_l = self.chain.combo(h.segment, h.weights[l]);
                let mut c: Vec<(usize, f64)> =
                    dot_coeffs(&q_l, &h.normal).map(|(j, v)| (j, -v)).collect();
                c.extend(sl.map(|sl| (sl, -1.0)));
                rows.leq(c, h.normal.dot(&(q_l.offset - h.offsets[l])) - h.radius);
            }
        }
        // ℓ_f ≥ |w − P2_m|, w the cost-to-go waypoint (the goal itself
        // without a guide); the guide's rest beyond w is a constant here.
        if let Some(lfv) = lf {
            let end = &self.chain.points[nscored - 1][2];
            let [(rx, bx), (ry, by)] = point_rows(end, -1.0);
            let w = lin.to_go.waypoint;
            rows.soc(vec![
                (vec![(lfv, -1.0)], 0.0),
                (rx, w.x + bx),
                (ry, w.y + by),
            ]);
        }
        // The holding circle's centre clear of nearby static obstacles, soft:
        // one slack for the deepest intrusion, priced by the loiter weight.
        if let Some(l) = lin.loiter.as_ref().filter(|l| !l.near.is_empty()) {
            let sl = slack();
            rows.leq([(sl, -1.0)], 0.0);
            q.push((sl, p.settings.loiter_weight));
            let gz = |g: &[f64]| g.iter().zip(&lin.z_bar).map(|(a, b)| a * b).sum::<f64>();
            let base = l.centre - Vec2::new(gz(&l.gradient[0]), gz(&l.gradient[1]));
            for (o, r, n) in &l.near {
                // n·(base + G z − o) ≥ R + r − s
                let mut c: Vec<(usize, f64)> = (0..nz)
                    .map(|j| (j, -(n.x * l.gradient[0][j] + n.y * l.gradient[1][j])))
                    .collect();
                c.push((sl, -1.0));
                rows.leq(c, n.dot(&(base - o)) - l.radius - r);
            }
        }
        let nx = next_var;
        for &sl in &slacks {
            rows.leq([(sl, -1.0)], 0.0);
            q.push((sl, mu));
        }
        // Objective.
        let length_weight = match p.cost.objective {
            Objective::Length => 1.0,
            Objective::Time => p.time_length_weight(),
            Objective::Energy => 0.0,
        };
        let to_go_weight = match p.cost.objective {
            Objective::Length => 1.0,
            Objective::Time => 1.0 / p.limits.max_speed(),
            Objective::Energy => p.cost.optimal_energy_per_metre,
        };
        if length_weight > 0.0 {
            for i in 0..nscored {
                for k in 0..g {
                    q.push((
                        s_base + i * g + k,
                        length_weight * self.rule.weights[k] / scale,
                    ));
                }
            }
        }
        if let Some(lfv) = lf {
            q.push((lfv, to_go_weight / scale));
        }
        if p.cost.objective == Objective::Energy {
            for i in 0..nscored {
                for (k, &t) in self.rule.nodes.iter().enumerate() {
                    let (u, s, _h, h1, h2) = lin.energy[i][k];
                    let w = self.rule.weights[k] / scale;
                    let d = self.chain.combo(i, derivative_weights(t));
                    // δ = u·B'(z) − s̄ = a·z + β
                    let a: Vec<(usize, f64)> =
                        dot_coeffs(&d, &u).filter(|(_, v)| *v != 0.0).collect();
                    let beta = u.dot(&d.offset) - s;
                    for &(j, aj) in &a {
                        q.push((j, w * (h1 + h2 * beta) * aj));
                        for &(m, am) in &a {
                            if m >= j {
                                pm.push((j, m, w * h2 * aj * am));
                            }
                        }
                    }
                }
            }
        }
        let mut qv = vec![0.0; nx];
        for (j, v) in q {
            qv[j] += v;
        }
        let (pi, pj, pv): (Vec<_>, Vec<_>, Vec<_>) =
            pm.into_iter()
                .fold((vec![], vec![], vec![]), |mut acc, (a, b, v)| {
                    acc.0.push(a);
                    acc.1.push(b);
                    acc.2.push(v);
                    acc
                });
        let pmat = CscMatrix::new_from_triplets(nx, nx, pi, pj, pv);
        let amat = CscMatrix::new_from_triplets(rows.n, nx, rows.i, rows.j, rows.v);
        self.stats.max_rows = self.stats.max_rows.max(rows.n);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(60)
            .presolve_enable(false)
            // The exact check, not the subproblem, certifies the plan, and the
            // SCP only needs steps good to well under the planning margins.
            .tol_gap_abs(1e-6)
            .tol_gap_rel(1e-6)
            .tol_feas(1e-7)
            // The data is already in metres and unit weights, and the KKT
            // systems are tiny: equilibration and iterative refinement cost
            // about 40% of each solve and changed neither the IPM iteration
            // count nor any arrival in measurement.
            .equilibrate_enable(false)
            .iterative_refinement_enable(false)
            .build()
            .ok()?;
        self.stats.solves += 1;
        let mut solver = match DefaultSolver::new(&pmat, &qv, &amat, &rows.b, &rows.cones, settings)
        {
            Ok(s) => s,
            Err(_) => {
                self.stats.solver_failures += 1;
                return None;
            }
        };
        solver.solve();
        self.stats.solver_ms += solver.solution.solve_time * 1e3;
        self.stats.ipm_iterations += solver.solution.iterations as usize;
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Some(solver.solution.x[..nz].to_vec())
            }
            _ => {
                self.stats.solver_failures += 1;
                None
            }
        }
    }

    /// One more step, inside a small trust region, from an iterate that the
    /// exact check rejects by a hair. The length and obstacle models carry
    /// corrections from the previous linearisation, so the step that ends
    /// the run can overshoot a limit it is pressed against by the square of
    /// its length (measured: ℓ_max exceeded by 1e-6 to 6e-5 m on 6% of
    /// time-objective warm starts, each then dropped for a fresh start
    /// costing about ten solves). Relinearised at the iterate itself, the
    /// model is exact there, and a step this short brings it back inside.
    fn polish(
        &mut self,
        z: &[f64],
        curves: &[QuadBezier],
    ) -> Option<(Vec<f64>, Vec<QuadBezier>, Verdict)> {
        let p = self.problem;
        let (mut z, mut curves) = (z.to_vec(), curves.to_vec());
        for _ in 0..2 {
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
            z = self.solve_subproblem(&lin, &curves, trust)?;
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
        let p = self.problem;
        let s = p.settings;
        let mut z = z0;
        let mut curves = p.curves(&z);
        let mut trust = s.initial_trust_radius;
        let mut accepted = 0;
        let mut violations: Vec<f64> = Vec::new();
        // The exact check of the iterate the early stop accepted, reused.
        let mut settled = None;
        for _ in 0..s.max_iterations {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
            self.stats.iterations += 1;
            let lin = self.linearize(&z, &curves, trust);
            let Some(z_new) = self.solve_subproblem(&lin, &curves, trust) else {
                self.stats.rejected_steps += 1;
                trust *= 0.25;
                if trust < s.min_trust_radius {
                    break;
                }
                continue;
            };
            let new_curves = p.curves(&z_new);
            let model_old = self.model_merit(&lin, &z, &curves);
            let model_new = self.model_merit(&lin, &z_new, &new_curves);
            let predicted = model_old - model_new;
            if predicted <= s.tolerance * 1e-3 {
                break;
            }
            let (merit_new, violation_new) = self.true_merit(&lin, &new_curves);
            let actual = self.true_merit(&lin, &curves).0 - merit_new;
            let ratio = actual / predicted;
            let step = z
                .iter()
                .zip(&z_new)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if ratio >= 0.1 {
                z = z_new;
                curves = new_curves;
                if ratio > 0.75 && step > 0.9 * trust {
                    trust = (2.0 * trust).min(s.max_trust_radius);
                } else if ratio < 0.25 {
                    trust *= 0.5;
                }
                if predicted < s.tolerance {
                    break;
                }
                accepted += 1;
                violations.push(violation_new);
                if s.stall_steps > 0 && violations.len() > s.stall_steps {
                    let now = violations[violations.len() - 1];
                    let before = violations[violations.len() - 1 - s.stall_steps];
                    if now > 1e-6 && now > 0.5 * before {
                        break;
                    }
                }
                // An arriving window has no next window to carry on the
                // optimisation, and is small: it runs to convergence.
                if self.receding
                    && s.early_accept_after > 0
                    && !p.terminal
                    && accepted >= s.early_accept_after
                    && predicted < s.early_tolerance
                {
                    let check = p.verify(&curves);
                    if check.violations.is_empty() {
                        settled = Some(check);
                        break;
                    }
                }
            } else {
                self.stats.rejected_steps += 1;
                trust = 0.4 * step.min(trust);
            }
            if trust < s.min_trust_radius {
                break;
            }
        }
        let mut verdict = settled.unwrap_or_else(|| p.verify(&curves));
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
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn perturbed(c: &QuadBezier, l: usize, axis: usize, h: f64) -> QuadBezier {
        let mut d = *c;
        d.p[l][axis] += h;
        d
    }

    proptest! {
        /// The arc-length gradient agrees with finite differences, and the
        /// curvature restriction is conservative and linearised correctly.
        #[test]
        fn length_gradient_and_curvature_rows_are_right(
            px in proptest::collection::vec(-10.0..10.0f64, 6),
        ) {
            let c = QuadBezier::new(Vec2::new(px[0], px[1]), Vec2::new(px[2], px[3]), Vec2::new(px[4], px[5]));
            prop_assume!(c.max_curvature() < 0.5);
            let (len, g) = length_gradient(&c);
            prop_assert!((len - c.arc_length()).abs() < 1e-9);
            let (u, rho) = curvature_direction(&c);
            prop_assume!(rho > 0.5);
            // Conservative: the certified bound is never below the truth.
            prop_assert!(restricted_curvature(&c, u) >= c.max_curvature() * (1.0 - 1e-12));
            let restriction = CurvatureRestriction::at(&c);
            // Rows and merit agree with the restricted curvature only where
            // ρ̄ is the iterate's own ρ, not kept from zero (a leg ten times
            // the other's).
            prop_assume!(restriction.rho == rho);
            let rows = restriction.rows(&c, 5.0);
            let worst = rows.iter().map(|r| r.0).fold(f64::MIN, f64::max);
            prop_assert!((worst - (5.0 * restricted_curvature(&c, u) - 1.0)).abs() < 1e-9);
            prop_assert!((restriction.excess(&c, 5.0) - worst).abs() < 1e-9);
            // The row that is worst now, if clearly so, is the excess's
            // gradient: the merit and the model agree to first order.
            let mut order: Vec<usize> = (0..4).collect();
            order.sort_by(|&i, &j| rows[j].0.total_cmp(&rows[i].0));
            let active = (rows[order[0]].0 - rows[order[1]].0 > 1e-3).then_some(order[0]);
            let h = 1e-6;
            for l in 0..3 {
                for axis in 0..2 {
                    let (up, down) = (perturbed(&c, l, axis, h), perturbed(&c, l, axis, -h));
                    let fd = (up.arc_length() - down.arc_length()) / (2.0 * h);
                    prop_assert!((fd - g[l][axis]).abs() < 1e-5 * (1.0 + fd.abs()));
                    // Each row is affine in the legs except the a×b term,
                    // whose directional derivative it reproduces.
                    let ru = restriction.rows(&up, 5.0);
                    let rd = restriction.rows(&down, 5.0);
                    for k in 0..4 {
                        let fk = (ru[k].0 - rd[k].0) / (2.0 * h);
                        prop_assert!((fk - rows[k].1[l][axis]).abs() < 1e-4 * (1.0 + fk.abs()));
                    }
                    if let Some(k) = active {
                        let fe = (restriction.excess(&up, 5.0) - restriction.excess(&down, 5.0)) / (2.0 * h);
                        prop_assert!((fe - rows[k].1[l][axis]).abs() < 1e-4 * (1.0 + fe.abs()));
                    }
                }
            }
        }
    }

    /// A straight two-segment window flown at `length` per segment.
    fn straight_window(length: f64) -> (WindowProblem<'static>, Vec<QuadBezier>) {
        let config = crate::horizon::PlannerConfig::default();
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
    fn triangle_distance_is_zero_inside_and_exact_outside() {
        let tri = [
            Vec2::new(-1.0, -1.0),
            Vec2::new(2.0, -1.0),
            Vec2::new(-1.0, 2.0),
        ];
        assert_eq!(triangle_closest_to_origin(&tri), Vec2::zeros());
        let far = tri.map(|p| p + Vec2::new(5.0, 0.0));
        let q = triangle_closest_to_origin(&far);
        assert!((q - Vec2::new(4.0, 0.0)).norm() < 1e-12);
    }
}
