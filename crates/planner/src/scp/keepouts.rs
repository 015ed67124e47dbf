//! Keep-out clearance: as for obstacles (`obstacles`), each de Casteljau
//! sub-curve's hull, relative to the disc's track, kept outside the disc by
//! a half-plane. The track is another aircraft's segment over the same
//! interval or a constant-velocity centre, so the relative curve is again a
//! quadratic Bézier (see `keepout`), and a growing disc is held at its
//! radius at the sub-curve's end, its largest there.

use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::obstacles::{hull_normal, largest_move, HullRows, Obstacles};
use super::subproblem::Subproblem;
use crate::bezier::{sub_curve_weights, triangle_closest_to_origin, QuadBezier};
use crate::keepout::Keepout;

pub(super) struct Keepouts {
    /// Curves whose control points all moved less than this (∞-norm) from
    /// the iterate's keep every screened-out pair clear.
    clear_move: f64,
    hulls: Vec<HullRows>,
    screened_out: Vec<ScreenedOut>,
}

/// A sub-curve/disc pair left out of the subproblem, judged exactly.
#[derive(Debug, Clone, Copy)]
struct ScreenedOut {
    segment: usize,
    u0: f64,
    u1: f64,
    keepout: usize,
}

/// Segment i's curve relative to the disc's centre, the centre's own
/// curve, and the interval [t0, t0 + Δt] it is flown over; `None` where the
/// track does not exist.
fn relative(
    cx: &Context,
    k: &Keepout,
    c: &QuadBezier,
    i: usize,
) -> Option<(QuadBezier, QuadBezier, f64)> {
    let p = cx.problem;
    let dt = p.limits.segment_time;
    let t0 = p.start_time + i as f64 * dt;
    let centre = k.centre_over(t0, dt)?;
    let rel = QuadBezier::new(
        c.p[0] - centre.p[0],
        c.p[1] - centre.p[1],
        c.p[2] - centre.p[2],
    );
    Some((rel, centre, t0))
}

impl Keepouts {
    /// The radius a sub-curve ending at fraction `u1` of a segment from `t0`
    /// must keep: the disc's largest over the sub-curve, plus the margin.
    fn radius(cx: &Context, k: &Keepout, t0: f64, u1: f64) -> f64 {
        let p = cx.problem;
        k.radius_at(t0 + u1 * p.limits.segment_time) + p.settings.radius_margin
    }

    fn screen_pair(&mut self, cx: &Context, c: &QuadBezier, i: usize, j: usize, screen: f64) {
        let p = cx.problem;
        let k = &p.keepouts[j];
        let Some((rel, centre, t0)) = relative(cx, k, c, i) else {
            return;
        };
        let n = if i < p.segments {
            p.settings.subcurves
        } else {
            p.settings.tail_subcurves.max(1)
        };
        for s in 0..n {
            let (u0, u1) = (s as f64 / n as f64, (s + 1) as f64 / n as f64);
            let radius = Keepouts::radius(cx, k, t0, u1);
            let sub = rel.sub_curve(u0, u1);
            let closest = triangle_closest_to_origin(&sub.p);
            let dist = closest.norm();
            if dist - radius > screen {
                self.screened_out.push(ScreenedOut {
                    segment: i,
                    u0,
                    u1,
                    keepout: j,
                });
                continue;
            }
            self.hulls.push(HullRows {
                segment: i,
                weights: sub_curve_weights(u0, u1),
                offsets: centre.sub_curve(u0, u1).p,
                normal: hull_normal(&sub, closest, dist),
                radius,
            });
        }
    }

    fn screened_out_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier]) -> f64 {
        // As for obstacles: only a step that left the trust region can
        // reach a screened-out pair.
        if largest_move(curves, at) < self.clear_move {
            return 0.0;
        }
        self.screened_out
            .iter()
            .map(|s| {
                let k = &cx.problem.keepouts[s.keepout];
                let Some((rel, _, t0)) = relative(cx, k, &curves[s.segment], s.segment) else {
                    return 0.0;
                };
                let sub = rel.sub_curve(s.u0, s.u1);
                let radius = Keepouts::radius(cx, k, t0, s.u1);
                if triangle_closest_to_origin(&sub.p).norm() >= radius {
                    return 0.0;
                }
                (radius - sub.closest_to_origin().0).max(0.0)
            })
            .sum()
    }

    fn add_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier], tally: &mut Tally) {
        for h in &self.hulls {
            tally.violation += h.violation(curves);
        }
        tally.violation += self.screened_out_violation(cx, at, curves);
    }
}

impl ConstraintKind for Keepouts {
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self {
        let mut out = Keepouts {
            clear_move: trust + cx.problem.settings.screen_buffer / std::f64::consts::SQRT_2,
            hulls: Vec::new(),
            screened_out: Vec::new(),
        };
        let screen = Obstacles::screen_radius(cx, trust);
        for (i, c) in at.curves.iter().enumerate() {
            for j in 0..cx.problem.keepouts.len() {
                out.screen_pair(cx, c, i, j, screen);
            }
        }
        out
    }

    fn window_rows(&self, cx: &Context, at: &Iterate, sub: &mut Subproblem) {
        for h in &self.hulls {
            h.emit(cx, at, sub);
        }
    }

    fn window_model_violation(&self, cx: &Context, trial: &Trial, tally: &mut Tally) {
        self.add_violation(cx, trial.at, trial.curves, tally);
    }

    fn window_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier], tally: &mut Tally) {
        self.add_violation(cx, at, curves, tally);
    }
}
