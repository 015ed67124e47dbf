//! Obstacle clearance: each de Casteljau sub-curve's hull, relative to the
//! obstacle's motion, kept outside the obstacle's circle by a half-plane.
//! Pairs too far for any step inside the trust region to reach are screened
//! out of the subproblem and judged exactly in the merit.

use super::chain::dot_coeffs;
use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::subproblem::Subproblem;
use crate::bezier::{sub_curve_weights, triangle_closest_to_origin, QuadBezier, Vec2};
use crate::obstacles::Obstacle;

pub(super) struct Obstacles {
    /// Curves whose control points all moved less than this (∞-norm) from
    /// the iterate's keep every screened-out pair clear.
    clear_move: f64,
    hulls: Vec<HullRows>,
    screened_out: Vec<ScreenedOut>,
}

/// A half-plane keeping one sub-curve's relative hull outside one circle:
/// normal · (Q_l(z) − C_l) ≥ radius for l = 0, 1, 2.
#[derive(Debug, Clone)]
pub(super) struct HullRows {
    pub(super) segment: usize,
    pub(super) weights: [[f64; 3]; 3],
    pub(super) offsets: [Vec2; 3],
    pub(super) normal: Vec2,
    pub(super) radius: f64,
}

impl HullRows {
    /// The three rows, with a slack only when the iterate violates them (a
    /// pair the iterate satisfies stays satisfied: the iterate itself is a
    /// feasible point of the subproblem).
    pub(super) fn emit(&self, cx: &Context, at: &Iterate, sub: &mut Subproblem) {
        let sl = sub.slack_if(self.violation(&at.curves) > 1e-9);
        for l in 0..3 {
            let q_l = cx.chain.combo(self.segment, self.weights[l]);
            let mut c: Vec<(usize, f64)> =
                dot_coeffs(&q_l, &self.normal).map(|(j, v)| (j, -v)).collect();
            c.extend(sl.map(|sl| (sl, -1.0)));
            sub.rows
                .leq(c, self.normal.dot(&(q_l.offset - self.offsets[l])) - self.radius);
        }
    }

    pub(super) fn violation(&self, curves: &[QuadBezier]) -> f64 {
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

/// How far (∞-norm) any control point of `curves` moved from the iterate's.
pub(super) fn largest_move(curves: &[QuadBezier], at: &Iterate) -> f64 {
    curves
        .iter()
        .zip(&at.curves)
        .flat_map(|(c, b)| (0..3).map(move |l| (c.p[l] - b.p[l]).amax()))
        .fold(0.0, f64::max)
}


/// The half-plane's normal: from the circle's centre to the hull's closest
/// point, or, with the centre inside the hull, to the sub-curve's closest
/// point, or across the sub-curve where it passes through the centre.
pub(super) fn hull_normal(sub: &QuadBezier, closest: Vec2, dist: f64) -> Vec2 {
    if dist > 1e-9 {
        return closest / dist;
    }
    let (d, t) = sub.closest_to_origin();
    if d > 1e-9 {
        sub.point(t) / d
    } else {
        let tan = sub.derivative(t);
        let tn = tan.norm().max(1e-12);
        Vec2::new(-tan.y, tan.x) / tn
    }
}

impl Obstacles {
    /// Pairs farther than this cannot be reached by any step inside the
    /// trust region (see the trust-region rows), so leaving them out of the
    /// subproblem loses nothing.
    pub(super) fn screen_radius(cx: &Context, trust: f64) -> f64 {
        std::f64::consts::SQRT_2 * trust + cx.problem.settings.screen_buffer
    }

    /// Screens segment i against obstacle j, sub-curve by sub-curve: a
    /// half-plane for each near pair, the far ones set aside.
    fn screen_pair(&mut self, cx: &Context, c: &QuadBezier, i: usize, j: usize, screen: f64) {
        let p = cx.problem;
        let dt = p.limits.segment_time;
        let k = if i < p.segments {
            p.settings.subcurves
        } else {
            p.settings.tail_subcurves.max(1)
        };
        let t0 = p.start_time + i as f64 * dt;
        let o = &p.obstacles[j];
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
                self.screened_out.push(ScreenedOut {
                    segment: i,
                    u0,
                    u1,
                    obstacle: j,
                });
                continue;
            }
            let normal = hull_normal(&sub, closest, dist);
            let weights = sub_curve_weights(u0, u1);
            let offsets = weights.map(|w| centres[0] * w[0] + centres[1] * w[1] + centres[2] * w[2]);
            self.hulls.push(HullRows {
                segment: i,
                weights,
                offsets,
                normal,
                radius,
            });
        }
    }

    fn screened_out_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier]) -> f64 {
        let p = cx.problem;
        let dt = p.limits.segment_time;
        // Steps inside the trust region cannot reach a screened-out pair, so
        // only a step the solver let out of it (or none at all) is checked
        // pair by pair; done always, it was a noticeable share of a
        // window's time.
        if largest_move(curves, at) < self.clear_move {
            return 0.0;
        }
        self.screened_out
            .iter()
            .map(|s| {
                let o: &Obstacle = &p.obstacles[s.obstacle];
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

    /// The hull rows then the screened-out pairs, as the model and the
    /// exact merit both price them.
    fn add_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier], tally: &mut Tally) {
        for h in &self.hulls {
            tally.violation += h.violation(curves);
        }
        tally.violation += self.screened_out_violation(cx, at, curves);
    }
}

impl ConstraintKind for Obstacles {
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self {
        let mut out = Obstacles {
            // A hull vertex moves at most √2 times as far as the control
            // points, and a pair was screened out beyond √2·Δ + buffer.
            clear_move: trust + cx.problem.settings.screen_buffer / std::f64::consts::SQRT_2,
            hulls: Vec::new(),
            screened_out: Vec::new(),
        };
        let screen = Obstacles::screen_radius(cx, trust);
        for (i, c) in at.curves.iter().enumerate() {
            for j in 0..cx.problem.obstacles.len() {
                out.screen_pair(cx, c, i, j, screen);
            }
        }
        out
    }

    /// A pair the iterate already satisfies stays satisfied (the iterate
    /// itself is a feasible point of the subproblem), so only violated
    /// pairs need a slack: far fewer variables once the iterate is clear.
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

#[cfg(test)]
mod tests {
    use super::*;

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
