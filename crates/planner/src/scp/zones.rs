//! No-fly zone clearance: each de Casteljau sub-curve's hull kept beyond a
//! line that has the convex polygon on its far side, by the zone's margin.
//! The line is chosen at the iterate (`NoFlyZone::separating_line`): one of
//! the polygon's edges, or a line through one of its corners. Pairs too far
//! for any step inside the trust region to reach are screened out of the
//! subproblem and judged exactly in the merit.

use super::kind::{ConstraintKind, Context, Iterate, Tally, Trial};
use super::obstacles::{largest_move, HullRows, Obstacles};
use super::subproblem::Subproblem;
use crate::bezier::{sub_curve_weights, QuadBezier};

pub(super) struct Zones {
    /// Curves whose control points all moved less than this (∞-norm) from
    /// the iterate's keep every screened-out pair clear.
    clear_move: f64,
    hulls: Vec<HullRows>,
    screened_out: Vec<ScreenedOut>,
}

/// A sub-curve/zone pair left out of the subproblem, judged exactly.
#[derive(Debug, Clone, Copy)]
struct ScreenedOut {
    segment: usize,
    u0: f64,
    u1: f64,
    zone: usize,
}

impl Zones {
    fn screen_pair(&mut self, cx: &Context, c: &QuadBezier, i: usize, j: usize, screen: f64) {
        let p = cx.problem;
        let z = &p.zones[j];
        let margin = z.margin + p.settings.radius_margin;
        let n = if i < p.segments {
            p.settings.subcurves
        } else {
            p.settings.tail_subcurves.max(1)
        };
        for s in 0..n {
            let (u0, u1) = (s as f64 / n as f64, (s + 1) as f64 / n as f64);
            let sub = c.sub_curve(u0, u1);
            let (normal, corner, separation) = z.separating_line(&sub.p);
            if separation - margin > screen {
                self.screened_out.push(ScreenedOut {
                    segment: i,
                    u0,
                    u1,
                    zone: j,
                });
                continue;
            }
            // normal · (Q_l − corner) ≥ margin: the hull clears the line, and
            // the polygon lies behind it.
            self.hulls.push(HullRows {
                segment: i,
                weights: sub_curve_weights(u0, u1),
                offsets: [corner; 3],
                normal,
                radius: margin,
            });
        }
    }

    fn screened_out_violation(&self, cx: &Context, at: &Iterate, curves: &[QuadBezier]) -> f64 {
        // As for obstacles: only a step that left the trust region can
        // reach a screened-out pair.
        if largest_move(curves, at) < self.clear_move {
            return 0.0;
        }
        let p = cx.problem;
        self.screened_out
            .iter()
            .map(|s| {
                let z = &p.zones[s.zone];
                let sub = curves[s.segment].sub_curve(s.u0, s.u1);
                (-z.clearance(&sub) + p.settings.radius_margin).max(0.0)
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

impl ConstraintKind for Zones {
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self {
        let mut out = Zones {
            clear_move: trust + cx.problem.settings.screen_buffer / std::f64::consts::SQRT_2,
            hulls: Vec::new(),
            screened_out: Vec::new(),
        };
        let screen = Obstacles::screen_radius(cx, trust);
        for (i, c) in at.curves.iter().enumerate() {
            for j in 0..cx.problem.zones.len() {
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
