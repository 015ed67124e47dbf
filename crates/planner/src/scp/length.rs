//! Segment length bounds ℓ_min ≤ ℓ ≤ ℓ_max, with the speed epigraphs
//! s_ik ≥ |B'_i(t_k)| of the length model that the upper bound (and the
//! length objective) is written in.

use super::chain::{derivative_weights, dot, point_rows};
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::{QuadBezier, Vec2};
use crate::quadrature;

pub(super) struct Length {
    /// (ℓ(z̄), ∇ℓ over z) per segment.
    tangent: Vec<(f64, Vec<f64>)>,
}

/// (ℓ_min, ℓ_max) with the planning margin inside the exact limits.
fn bounds(p: &WindowProblem) -> (f64, f64) {
    let (l, s) = (&p.limits, &p.settings);
    (l.min_length + s.length_margin, l.max_length - s.length_margin)
}

/// The exact arc length and its gradient over the control points.
pub(super) fn length_gradient(c: &QuadBezier) -> (f64, [Vec2; 3]) {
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

impl Length {
    /// ℓ ≤ ℓ_max on the model: Σ_k w_k s_ik + correction.
    fn upper_row(&self, cx: &Context, at: &Iterate, i: usize, sub: &mut Subproblem) {
        let (_, lmax) = bounds(cx.problem);
        // As with the obstacle rows, a row the iterate satisfies needs no
        // slack: the iterate keeps the subproblem feasible.
        let model_len = cx.model_length(&at.curves[i], at.length_correction[i]);
        let sl = sub.slack_if(model_len - lmax > 1e-9);
        let mut coeffs: Vec<(usize, f64)> = (0..cx.rule.nodes.len())
            .map(|k| (sub.speed_var(i, k), cx.rule.weights[k]))
            .collect();
        coeffs.extend(sl.map(|sl| (sl, -1.0)));
        sub.rows.leq(coeffs, lmax - at.length_correction[i]);
    }

    /// ℓ ≥ ℓ_min by the tangent of the convex arc length (conservative).
    fn lower_row(&self, cx: &Context, at: &Iterate, i: usize, sub: &mut Subproblem) {
        let (lmin, _) = bounds(cx.problem);
        let (l0, gr) = &self.tangent[i];
        let sl = sub.slack_if(lmin - l0 > 1e-9);
        let gz = dot(gr, &at.z);
        let mut c: Vec<(usize, f64)> = gr.iter().enumerate().map(|(j, v)| (j, -v)).collect();
        c.extend(sl.map(|sl| (sl, -1.0)));
        sub.rows.leq(c, l0 - gz - lmin);
    }
}

impl ConstraintKind for Length {
    fn linearize(cx: &Context, at: &Iterate, _trust: f64) -> Self {
        let tangent = at
            .curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let (len, g) = length_gradient(c);
                (len, cx.chain.pull_back(i, &g))
            })
            .collect();
        Length { tangent }
    }

    fn segment_rows(&self, cx: &Context, at: &Iterate, i: usize, sub: &mut Subproblem) {
        for (k, &t) in cx.rule.nodes.iter().enumerate() {
            let d = cx.chain.combo(i, derivative_weights(t));
            let sv = sub.speed_var(i, k);
            let [rx, ry] = point_rows(&d, 1.0);
            sub.rows.soc(vec![(vec![(sv, -1.0)], 0.0), rx, ry]);
        }
        self.upper_row(cx, at, i, sub);
        if !cx.problem.may_be_short(i) {
            self.lower_row(cx, at, i, sub);
        }
    }

    fn segment_model_violation(&self, cx: &Context, trial: &Trial, i: usize, tally: &mut Tally) {
        let (lmin, lmax) = bounds(cx.problem);
        let len = cx.model_length(&trial.curves[i], trial.at.length_correction[i]);
        tally.violation += (len - lmax).max(0.0);
        if !cx.problem.may_be_short(i) {
            let (l0, g) = &self.tangent[i];
            tally.violation += (lmin - (l0 + trial.lin_at(g))).max(0.0);
        }
    }

    fn segment_violation(
        &self,
        cx: &Context,
        _at: &Iterate,
        curves: &[QuadBezier],
        i: usize,
        tally: &mut Tally,
    ) {
        let (lmin, lmax) = bounds(cx.problem);
        let len = curves[i].arc_length();
        tally.violation += (len - lmax).max(0.0);
        if !cx.problem.may_be_short(i) {
            tally.violation += (lmin - len).max(0.0);
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::scp::perturbed;
    use proptest::prelude::*;

    proptest! {
        /// The arc-length gradient agrees with finite differences.
        #[test]
        fn length_gradient_is_right(
            px in proptest::collection::vec(-10.0..10.0f64, 6),
        ) {
            let c = QuadBezier::new(Vec2::new(px[0], px[1]), Vec2::new(px[2], px[3]), Vec2::new(px[4], px[5]));
            prop_assume!(c.max_curvature() < 0.5);
            let (len, g) = length_gradient(&c);
            prop_assert!((len - c.arc_length()).abs() < 1e-9);
            let h = 1e-6;
            for l in 0..3 {
                for axis in 0..2 {
                    let (up, down) = (perturbed(&c, l, axis, h), perturbed(&c, l, axis, -h));
                    let fd = (up.arc_length() - down.arc_length()) / (2.0 * h);
                    prop_assert!((fd - g[l][axis]).abs() < 1e-5 * (1.0 + fd.abs()));
                }
            }
        }
    }
}
