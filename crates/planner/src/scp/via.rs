//! Waypoint passing: a point of the planned chain kept inside the
//! waypoint's acceptance disc (shrunk by `VIA_SHRINK` so that the exact
//! check, which asks for the radius itself, passes with room).
//!
//! The point is B_k(u) of segment k at parameter u, both chosen at the
//! iterate as the chain's closest approach to the waypoint. B_k(u) is an
//! affine function of the decision vector, and the disc is convex, so the
//! row |B_k(u) − w| ≤ r is a second-order cone that holds exactly wherever
//! the subproblem's solution satisfies it: there is no linearisation error.

use super::chain::point_rows;
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::QuadBezier;
use crate::waypoint::closest_approach;

/// The acceptance disc is kept at this fraction of its radius.
pub(super) const VIA_SHRINK: f64 = 0.9;

pub(super) struct Via {
    /// (segment, parameter) of the point kept in the disc; `None` without a
    /// waypoint to pass.
    point: Option<(usize, f64)>,
}

/// The planned segment and parameter of the chain's closest approach to
/// the window's waypoint, and its distance.
pub(super) fn closest_on_chain(p: &WindowProblem, curves: &[QuadBezier]) -> Option<(usize, f64, f64)> {
    let w = p.via?;
    curves[..p.segments.min(curves.len())]
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (d, u) = closest_approach(c, w.position);
            (i, u, d)
        })
        .min_by(|a, b| a.2.total_cmp(&b.2))
}

fn excess(p: &WindowProblem, c: &QuadBezier, u: f64) -> f64 {
    let w = p.via.expect("a via point only with a waypoint");
    ((c.point(u) - w.position).norm() - VIA_SHRINK * w.radius).max(0.0)
}

impl ConstraintKind for Via {
    fn linearize(cx: &Context, at: &Iterate, _trust: f64) -> Self {
        Via {
            point: closest_on_chain(cx.problem, &at.curves).map(|(i, u, _)| (i, u)),
        }
    }

    fn window_rows(&self, cx: &Context, _at: &Iterate, sub: &mut Subproblem) {
        let (Some((i, u)), Some(w)) = (self.point, cx.problem.via) else {
            return;
        };
        let mut d = cx.chain.combo(i, [(1.0 - u) * (1.0 - u), 2.0 * u * (1.0 - u), u * u]);
        d.offset -= w.position;
        let sl = sub.slack();
        let [rx, ry] = point_rows(&d, 1.0);
        sub.rows
            .soc(vec![(vec![(sl, -1.0)], VIA_SHRINK * w.radius), rx, ry]);
    }

    fn window_model_violation(&self, cx: &Context, trial: &Trial, tally: &mut Tally) {
        if let Some((i, u)) = self.point {
            tally.violation += excess(cx.problem, &trial.curves[i], u);
        }
    }

    fn window_violation(&self, cx: &Context, _at: &Iterate, curves: &[QuadBezier], tally: &mut Tally) {
        if let Some((i, u, _)) = closest_on_chain(cx.problem, curves) {
            tally.violation += excess(cx.problem, &curves[i], u);
        }
    }
}
