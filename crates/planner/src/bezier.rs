//! Quadratic Bézier segments: evaluation, arc length, curvature, subdivision
//! and exact closest approach.

use crate::quadrature;
use nalgebra::Vector2;

/// A point or displacement (x, y) in the mission plane, m; also used for
/// velocities, m/s.
pub type Vec2 = Vector2<f64>;

/// `a × b`, the z-component of the 3-D cross product.
pub fn cross(a: &Vec2, b: &Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// B(t) = (1-t)² P0 + 2(1-t)t P1 + t² P2, for t in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadBezier {
    /// Control points P0, P1, P2: the curve runs from P0 to P2, tangent to
    /// P0→P1 at its start and to P1→P2 at its end.
    pub p: [Vec2; 3],
}

impl QuadBezier {
    /// The segment with control points P0, P1, P2.
    pub fn new(p0: Vec2, p1: Vec2, p2: Vec2) -> Self {
        QuadBezier { p: [p0, p1, p2] }
    }

    /// B(t) at t in [0, 1]; when flown, t is the fraction of the segment's
    /// duration elapsed (not of its arc length).
    pub fn point(&self, t: f64) -> Vec2 {
        let [w0, w1, w2] = bernstein(t);
        self.p[0] * w0 + self.p[1] * w1 + self.p[2] * w2
    }

    /// dB/dt = 2 w(t) with w(t) = (1-t)a + t b, a = P1-P0, b = P2-P1.
    pub fn derivative(&self, t: f64) -> Vec2 {
        let (a, b) = self.legs();
        ((1.0 - t) * a + t * b) * 2.0
    }

    /// The two legs of the control polygon.
    pub fn legs(&self) -> (Vec2, Vec2) {
        (self.p[1] - self.p[0], self.p[2] - self.p[1])
    }

    /// True arc length, in closed form: |B'(t)| = 2 sqrt(A t² + B t + C) with
    /// A = |b−a|², B = 2a·(b−a), C = |a|², whose integral is elementary.
    /// A nearly uniform-speed segment (A ≪ C) uses quadrature instead, where
    /// the closed form would cancel and the integrand is nearly constant.
    pub fn arc_length(&self) -> f64 {
        let (a, b) = self.legs();
        let d = b - a;
        let (qa, qb, qc) = (d.norm_squared(), 2.0 * a.dot(&d), a.norm_squared());
        if qa <= 1e-6 * qc || qa == 0.0 {
            return quadrature::accurate().integrate(|t| self.derivative(t).norm());
        }
        // k = (4AC − B²)/(4A²) = (a×d)²/A² ≥ 0: a sum of squares, so computed
        // from the cross product without cancellation.
        let k = (cross(&a, &d) / qa).powi(2);
        let f = |u: f64| {
            if k > 0.0 {
                0.5 * (u * (u * u + k).sqrt() + k * (u / k.sqrt()).asinh())
            } else {
                0.5 * u * u.abs()
            }
        };
        let u0 = qb / (2.0 * qa);
        2.0 * qa.sqrt() * (f(1.0 + u0) - f(u0))
    }

    /// Curvature at t: |B' × B''| / |B'|³ = |a × b| / (2 |w(t)|³).
    pub fn curvature(&self, t: f64) -> f64 {
        let (a, b) = self.legs();
        let w = (1.0 - t) * a + t * b;
        let n = w.norm();
        if n == 0.0 {
            return f64::INFINITY;
        }
        cross(&a, &b).abs() / (2.0 * n * n * n)
    }

    /// The parameter where the speed |w(t)| is least, which is where the
    /// curvature is greatest (B' × B'' is constant on a quadratic).
    pub fn slowest_parameter(&self) -> f64 {
        let (a, b) = self.legs();
        let d = b - a;
        let dd = d.norm_squared();
        if dd <= f64::EPSILON * (a.norm_squared() + b.norm_squared()) {
            return 0.0;
        }
        (-a.dot(&d) / dd).clamp(0.0, 1.0)
    }

    /// Exact maximum curvature over [0, 1]. A reversal (a cusp) is infinite.
    pub fn max_curvature(&self) -> f64 {
        let (a, b) = self.legs();
        let t = self.slowest_parameter();
        let w = (1.0 - t) * a + t * b;
        let scale = a.norm() + b.norm();
        let n = w.norm();
        if scale == 0.0 || n <= 1e-12 * scale {
            return f64::INFINITY;
        }
        cross(&a, &b).abs() / (2.0 * n * n * n)
    }

    /// The sub-curve on [u0, u1], by the blossom b(s, t) of the quadratic:
    /// its control points are b(u0,u0), b(u0,u1), b(u1,u1).
    pub fn sub_curve(&self, u0: f64, u1: f64) -> QuadBezier {
        let w = sub_curve_weights(u0, u1);
        let comb = |w: [f64; 3]| self.p[0] * w[0] + self.p[1] * w[1] + self.p[2] * w[2];
        QuadBezier::new(comb(w[0]), comb(w[1]), comb(w[2]))
    }

    /// Minimum of |B(t)| over t in [0, 1], and the parameter where it occurs.
    /// Exact: the stationary points of |B(t)|² are the real roots of a cubic.
    pub fn closest_to_origin(&self) -> (f64, f64) {
        let r0 = self.p[0];
        let a = self.p[1] - self.p[0];
        let b = self.p[0] - self.p[1] * 2.0 + self.p[2];
        // d/dt |B|² / 2 = (B·B) t³ + 3(A·B) t² + (2A·A + R0·B) t + R0·A
        let c3 = b.dot(&b);
        let c2 = 3.0 * a.dot(&b);
        let c1 = 2.0 * a.dot(&a) + r0.dot(&b);
        let c0 = r0.dot(&a);
        let mut best = (self.p[0].norm(), 0.0);
        let end = self.p[2].norm();
        if end < best.0 {
            best = (end, 1.0);
        }
        let (roots, n) = cubic_roots_in_unit_interval(c3, c2, c1, c0);
        for &t in &roots[..n] {
            let d = self.point(t).norm();
            if d < best.0 {
                best = (d, t);
            }
        }
        best
    }
}

/// Closest point of the triangle (a, b, c) to the origin; zero if inside.
/// A quadratic Bézier lies in the triangle of its control points, so the
/// norm of this point bounds the curve's distance from the origin below.
pub fn triangle_closest_to_origin(p: &[Vec2; 3]) -> Vec2 {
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

/// Bernstein weights of degree 2 at t.
pub fn bernstein(t: f64) -> [f64; 3] {
    let s = 1.0 - t;
    [s * s, 2.0 * s * t, t * t]
}

/// Weights on (P0, P1, P2) of the three control points of the sub-curve on
/// [u0, u1]; rows are the sub-curve's control points.
pub fn sub_curve_weights(u0: f64, u1: f64) -> [[f64; 3]; 3] {
    let blossom = |s: f64, t: f64| [(1.0 - s) * (1.0 - t), (1.0 - s) * t + s * (1.0 - t), s * t];
    [blossom(u0, u0), blossom(u0, u1), blossom(u1, u1)]
}

/// Real roots in [0, 1] of c3 t³ + c2 t² + c1 t + c0 (at most three; the
/// rest of the array is unused). Robust by bracketing: the cubic is monotone
/// between the roots of its derivative, so each sign change on such a piece
/// holds exactly one root, found by Newton's method kept inside the
/// bracket (`root_in_bracket`). Fixed arrays, no allocation: the exact check
/// calls this for every segment and obstacle pair.
fn cubic_roots_in_unit_interval(c3: f64, c2: f64, c1: f64, c0: f64) -> ([f64; 3], usize) {
    let f = |t: f64| ((c3 * t + c2) * t + c1) * t + c0;
    let df = |t: f64| (3.0 * c3 * t + 2.0 * c2) * t + c1;
    let mut breaks = [0.0; 4];
    let mut n_breaks = 1;
    let mut add_break = |r: f64| {
        if r > 0.0 && r < 1.0 {
            breaks[n_breaks] = r;
            n_breaks += 1;
        }
    };
    // f'(t) = 3c3 t² + 2c2 t + c1
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    if scale > 0.0 {
        if qa.abs() > 1e-14 * scale {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let q = -0.5 * (qb + qb.signum() * sq);
                if q != 0.0 {
                    let (r1, r2) = (q / qa, qc / q);
                    add_break(r1.min(r2));
                    add_break(r1.max(r2));
                } else {
                    add_break(0.0);
                }
            }
        } else if qb.abs() > 0.0 {
            add_break(-qc / qb);
        }
    }
    breaks[n_breaks] = 1.0;
    n_breaks += 1;
    let mut out = [0.0; 3];
    let mut n = 0;
    for w in breaks[..n_breaks].windows(2) {
        let (lo, hi) = (w[0], w[1]);
        let (flo, fhi) = (f(lo), f(hi));
        if flo == 0.0 {
            out[n] = lo;
            n += 1;
        } else if flo.signum() != fhi.signum() {
            out[n] = root_in_bracket(f, df, lo, hi, flo);
            n += 1;
        }
    }
    (out, n)
}

/// The root of `f` in [lo, hi], where f(lo) = `flo` and f(hi) has the other
/// sign: Newton steps from the middle, each one that would leave the
/// bracket replaced by bisection, so the bracket shrinks every step and
/// the root converges to the last bits.
fn root_in_bracket(
    f: impl Fn(f64) -> f64,
    df: impl Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    flo: f64,
) -> f64 {
    let mut t = 0.5 * (lo + hi);
    for _ in 0..100 {
        let ft = f(t);
        if ft == 0.0 {
            break;
        }
        if ft.signum() == flo.signum() {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - ft / df(t);
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - t).abs() <= 4.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE) {
            return next;
        }
        t = next;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    fn polyline_length(c: &QuadBezier, n: usize) -> f64 {
        (0..n)
            .map(|i| (c.point((i + 1) as f64 / n as f64) - c.point(i as f64 / n as f64)).norm())
            .sum()
    }

    #[test]
    fn straight_uniform_segment_has_chord_length() {
        let c = QuadBezier::new(v(0.0, 0.0), v(5.0, 0.0), v(10.0, 0.0));
        assert!((c.arc_length() - 10.0).abs() < 1e-12);
        assert_eq!(c.max_curvature(), 0.0);
    }

    #[test]
    fn reversal_is_an_infinite_curvature() {
        let c = QuadBezier::new(v(0.0, 0.0), v(5.0, 0.0), v(2.0, 0.0));
        assert!(c.max_curvature().is_infinite());
    }

    proptest! {
        #[test]
        fn arc_length_matches_dense_polyline(
            x1 in -10.0..10.0f64, y1 in -10.0..10.0f64, x2 in -10.0..10.0f64, y2 in -10.0..10.0f64,
        ) {
            let c = QuadBezier::new(v(0.0, 0.0), v(x1, y1), v(x2, y2));
                        let dense = polyline_length(&c, 20000);
            prop_assert!((c.arc_length() - dense).abs() < 1e-7 * (1.0 + dense));
        }

        #[test]
        fn curvature_matches_finite_differences(
            x1 in -10.0..10.0f64, y1 in -10.0..10.0f64, x2 in -10.0..10.0f64, y2 in -10.0..10.0f64,
            t in 0.05..0.95f64,
        ) {
            let c = QuadBezier::new(v(0.0, 0.0), v(x1, y1), v(x2, y2));
            prop_assume!(c.derivative(t).norm() > 1.0);
            let h = 1e-4;
            let d1 = (c.point(t + h) - c.point(t - h)) / (2.0 * h);
            let d2 = (c.point(t + h) - c.point(t) * 2.0 + c.point(t - h)) / (h * h);
            let fd = cross(&d1, &d2).abs() / d1.norm().powi(3);
            prop_assert!((c.curvature(t) - fd).abs() < 1e-4 * (1.0 + fd));
        }

        #[test]
        fn max_curvature_bounds_every_sample(
            x1 in -10.0..10.0f64, y1 in -10.0..10.0f64, x2 in -10.0..10.0f64, y2 in -10.0..10.0f64,
        ) {
            let c = QuadBezier::new(v(0.0, 0.0), v(x1, y1), v(x2, y2));
            let k = c.max_curvature();
            for i in 0..=400 {
                let t = i as f64 / 400.0;
                prop_assert!(c.curvature(t) <= k * (1.0 + 1e-9) + 1e-12);
            }
        }

        #[test]
        fn sub_curves_reproduce_the_curve_and_its_hull_contains_it(
            x0 in -10.0..10.0f64, y0 in -10.0..10.0f64,
            x1 in -10.0..10.0f64, y1 in -10.0..10.0f64, x2 in -10.0..10.0f64, y2 in -10.0..10.0f64,
            u0 in 0.0..0.5f64, du in 0.01..0.5f64, s in 0.0..1.0f64,
        ) {
            let c = QuadBezier::new(v(x0, y0), v(x1, y1), v(x2, y2));
            let u1 = u0 + du;
            let sub = c.sub_curve(u0, u1);
            let on_curve = c.point(u0 + s * du);
            prop_assert!((sub.point(s) - on_curve).norm() < 1e-9);
            // The point lies in the triangle of the sub-curve's control points:
            // its barycentric coordinates are the Bernstein weights, all ≥ 0.
            let w = bernstein(s);
            prop_assert!(w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn closest_approach_is_exact(
            x0 in -10.0..10.0f64, y0 in -10.0..10.0f64,
            x1 in -10.0..10.0f64, y1 in -10.0..10.0f64, x2 in -10.0..10.0f64, y2 in -10.0..10.0f64,
        ) {
            let c = QuadBezier::new(v(x0, y0), v(x1, y1), v(x2, y2));
            let (d, t) = c.closest_to_origin();
            prop_assert!((c.point(t).norm() - d).abs() < 1e-12);
            for i in 0..=2000 {
                let s = i as f64 / 2000.0;
                prop_assert!(c.point(s).norm() >= d - 1e-9);
            }
        }
    }
}
