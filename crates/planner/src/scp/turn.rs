//! The turn radius: curvature at most 1/r on every segment, by a convex
//! restriction of the curvature linearised at the iterate.

use super::chain::dot;
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::{cross, QuadBezier, Vec2};

pub(super) struct Turn {
    /// (r·κ(z̄) − 1, gradient over z) per segment, at a few parameters: the
    /// rows of `CurvatureRestriction::excess`, empty without a turn limit.
    rows: Vec<Vec<(f64, Vec<f64>)>>,
    /// Each segment's curvature restriction (none without a turn limit).
    restrictions: Vec<Option<CurvatureRestriction>>,
}

/// The turn radius with the planning margin outside the exact limit.
fn turn_radius(p: &WindowProblem) -> f64 {
    p.limits.min_turn_radius * (1.0 + p.settings.turn_margin_relative)
}

impl ConstraintKind for Turn {
    fn linearize(cx: &Context, at: &Iterate, _trust: f64) -> Self {
        let r_turn = turn_radius(cx.problem);
        let mut rows = Vec::new();
        let mut restrictions = Vec::new();
        for (i, c) in at.curves.iter().enumerate() {
            let restriction = (r_turn > 0.0).then(|| CurvatureRestriction::at(c));
            rows.push(restriction.map_or_else(Vec::new, |r| {
                r.rows(c, r_turn)
                    .into_iter()
                    .map(|(v, g)| (v, cx.chain.pull_back(i, &g)))
                    .collect()
            }));
            restrictions.push(restriction);
        }
        Turn { rows, restrictions }
    }

    /// One slack for all of a segment's rows, only if the iterate violates
    /// one (as with the length rows).
    fn segment_rows(&self, _cx: &Context, at: &Iterate, i: usize, sub: &mut Subproblem) {
        let bent = self.rows[i].iter().any(|(v, _)| *v > 1e-9);
        let sl = sub.slack_if(bent);
        for (v, gr) in &self.rows[i] {
            let gz = dot(gr, &at.z);
            let mut c: Vec<(usize, f64)> = gr.iter().enumerate().map(|(j, a)| (j, *a)).collect();
            c.extend(sl.map(|sl| (sl, -1.0)));
            sub.rows.leq(c, -v + gz);
        }
    }

    fn segment_model_violation(&self, _cx: &Context, trial: &Trial, i: usize, tally: &mut Tally) {
        tally.violation += self.rows[i]
            .iter()
            .map(|(v, g)| (v + trial.lin_at(g)).max(0.0))
            .fold(0.0, f64::max);
    }

    fn segment_violation(
        &self,
        cx: &Context,
        _at: &Iterate,
        curves: &[QuadBezier],
        i: usize,
        tally: &mut Tally,
    ) {
        if let Some(restriction) = self.restrictions[i] {
            tally.violation += restriction
                .excess(&curves[i], turn_radius(cx.problem))
                .max(0.0);
        }
    }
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
    /// trust region collapsed (measured: the ratio stayed negative at every
    /// trust radius).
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

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::scp::perturbed;
    use proptest::prelude::*;

    proptest! {
        /// The curvature restriction is conservative and linearised
        /// correctly (on the curves the length gradient is tested on).
        #[test]
        fn curvature_rows_are_right(
            px in proptest::collection::vec(-10.0..10.0f64, 6),
        ) {
            let c = QuadBezier::new(Vec2::new(px[0], px[1]), Vec2::new(px[2], px[3]), Vec2::new(px[4], px[5]));
            prop_assume!(c.max_curvature() < 0.5);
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
}
