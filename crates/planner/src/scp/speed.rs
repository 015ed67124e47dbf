//! Instantaneous speed limits: ℓ_min/Δt ≤ |B'(t)|/Δt ≤ ℓ_max/Δt at every
//! t, when the limits ask for them. |B'| is the norm of an affine function
//! of t: its maximum is at an end (two exact cones) and its minimum at the
//! slowest parameter (a tangent row there).

use super::chain::{derivative_weights, dot, point_rows};
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::QuadBezier;

pub(super) struct Speed {
    /// (min_t |B'|(z̄), gradient) per segment, for the instantaneous floor;
    /// none without instantaneous limits.
    slowest: Vec<Option<(f64, Vec<f64>)>>,
}

/// The cap on |B'| at the ends, with the planning margin.
fn parametric_cap(p: &WindowProblem) -> f64 {
    p.limits.max_length - p.settings.length_margin
}

impl Speed {
    /// The model's violation of segment i's limits: both ends' caps and
    /// the floor's tangent, summed before they join the tally.
    fn model_excess(&self, cx: &Context, trial: &Trial, i: usize) -> f64 {
        let p = cx.problem;
        if !p.limits.instantaneous_speed_limits {
            return 0.0;
        }
        let dt = p.limits.segment_time;
        let c = &trial.curves[i];
        let vmax = parametric_cap(p);
        let mut v =
            (c.derivative(0.0).norm() - vmax).max(0.0) + (c.derivative(1.0).norm() - vmax).max(0.0);
        if let (Some((s0, g)), false) = (&self.slowest[i], p.may_be_short(i)) {
            v += (p.limits.min_speed() * dt + p.settings.length_margin - (s0 + trial.lin_at(g)))
                .max(0.0);
        }
        v
    }
}

impl ConstraintKind for Speed {
    fn linearize(cx: &Context, at: &Iterate, _trust: f64) -> Self {
        let on = cx.problem.limits.instantaneous_speed_limits;
        let slowest = at
            .curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                on.then(|| {
                    let t = c.slowest_parameter();
                    let d = c.derivative(t);
                    let n = d.norm().max(1e-12);
                    let u = d / n;
                    let dw = derivative_weights(t);
                    let g = [u * dw[0], u * dw[1], u * dw[2]];
                    (n, cx.chain.pull_back(i, &g))
                })
            })
            .collect();
        Speed { slowest }
    }

    /// Every speed row has a slack of its own.
    fn segment_rows(&self, cx: &Context, at: &Iterate, i: usize, sub: &mut Subproblem) {
        let p = cx.problem;
        if !p.limits.instantaneous_speed_limits {
            return;
        }
        let dt = p.limits.segment_time;
        let vmax = parametric_cap(p);
        for t in [0.0, 1.0] {
            let d = cx.chain.combo(i, derivative_weights(t));
            let sl = sub.slack();
            let [rx, ry] = point_rows(&d, 1.0);
            sub.rows.soc(vec![(vec![(sl, -1.0)], vmax), rx, ry]);
        }
        if let (Some((s0, gr)), false) = (&self.slowest[i], p.may_be_short(i)) {
            let sl = sub.slack();
            let gz = dot(gr, &at.z);
            let mut c: Vec<(usize, f64)> = gr.iter().enumerate().map(|(j, v)| (j, -v)).collect();
            c.push((sl, -1.0));
            sub.rows.leq(
                c,
                s0 - gz - p.limits.min_speed() * dt - p.settings.length_margin,
            );
        }
    }

    fn segment_model_violation(&self, cx: &Context, trial: &Trial, i: usize, tally: &mut Tally) {
        tally.violation += self.model_excess(cx, trial, i);
    }

    fn segment_violation(
        &self,
        cx: &Context,
        _at: &Iterate,
        curves: &[QuadBezier],
        i: usize,
        tally: &mut Tally,
    ) {
        let p = cx.problem;
        if !p.limits.instantaneous_speed_limits {
            return;
        }
        let (c, dt) = (&curves[i], p.limits.segment_time);
        let vmax = parametric_cap(p);
        tally.violation +=
            (c.derivative(0.0).norm() - vmax).max(0.0) + (c.derivative(1.0).norm() - vmax).max(0.0);
        if !p.may_be_short(i) {
            let slow = c.derivative(c.slowest_parameter()).norm();
            tally.violation += (p.limits.min_speed() * dt + p.settings.length_margin - slow).max(0.0);
        }
    }
}
