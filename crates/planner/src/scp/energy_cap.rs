//! Energy speed caps: under the energy objective, |B'| just below the
//! propulsive efficiency's cut-off, where the energy per metre grows
//! without bound. The quadrature nodes of the energy model are interior, so
//! without this an end of a segment can cross the cut-off unseen
//! (measured: a last segment's end past the cut-off, its energy exploding).
//!
//! The cap guards the energy model; it is no limit of the plan (the exact
//! check knows none), so the exact violation leaves it out and only the
//! model prices it.

use super::chain::{derivative_weights, point_rows};
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::aircraft::Aircraft;
use crate::objectives::Objective;

pub(super) struct EnergyCap {
    /// (segment, end) pairs whose parametric speed is capped below the
    /// efficiency cut-off (energy objective only).
    caps: Vec<(usize, f64)>,
}

/// Parametric speed |B'| just below the propulsive efficiency's cut-off.
fn cap(p: &WindowProblem) -> f64 {
    0.99 * Aircraft::EFFICIENCY_CUTOFF_SPEED * p.limits.segment_time
}

impl ConstraintKind for EnergyCap {
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self {
        let p = cx.problem;
        let mut caps = Vec::new();
        if p.cost.objective != Objective::Energy {
            return EnergyCap { caps };
        }
        // |B'| is convex in t, so its maximum over the segment is at an
        // end: capping both ends caps the whole segment, exactly. An end
        // gets its cap when the step could carry it there: B'(1) =
        // 2(P2 − P1), and each point moves at most √2·Δ.
        let reach = 4.0 * std::f64::consts::SQRT_2 * trust;
        for (i, c) in at.curves.iter().enumerate() {
            for t in [0.0, 1.0] {
                if i < p.scored(&at.curves).len() && c.derivative(t).norm() + reach >= cap(p) {
                    caps.push((i, t));
                }
            }
        }
        EnergyCap { caps }
    }

    fn window_rows(&self, cx: &Context, _at: &Iterate, sub: &mut Subproblem) {
        for &(i, t) in &self.caps {
            let d = cx.chain.combo(i, derivative_weights(t));
            let sl = sub.slack();
            let [rx, ry] = point_rows(&d, 1.0);
            sub.rows.soc(vec![(vec![(sl, -1.0)], cap(cx.problem)), rx, ry]);
        }
    }

    fn window_model_violation(&self, cx: &Context, trial: &Trial, tally: &mut Tally) {
        for &(i, t) in &self.caps {
            tally.violation += (trial.curves[i].derivative(t).norm() - cap(cx.problem)).max(0.0);
        }
    }
}
