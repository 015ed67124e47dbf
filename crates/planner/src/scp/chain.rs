//! The chain as an affine map of the decision vector.
//!
//! Every control point is an affine function of the free points with the
//! same coefficient on x and y, because C1 continuity
//! (P1_{i+1} = 2 P2_i − P1_i) and P0_{i+1} = P2_i are linear and act on both
//! coordinates alike.

use super::WindowProblem;
use crate::bezier::Vec2;

/// Control point = Σ_k alpha[k] · v_k + offset, where v_k is the k-th free
/// point of the decision vector.
#[derive(Debug, Clone)]
pub(super) struct AffinePoint {
    pub(super) alpha: Vec<f64>,
    pub(super) offset: Vec2,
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
pub(super) struct Chain {
    pub(super) points: Vec<[AffinePoint; 3]>,
    /// Number of free points; z has 2·nv entries.
    pub(super) nv: usize,
}

impl Chain {
    /// The map of `problem`'s planned segments and viability tail.
    pub(super) fn of(problem: &WindowProblem) -> Chain {
        let nv = problem.free_points();
        let mut next = 0;
        let mut points = Vec::with_capacity(problem.total_segments());
        let mut p0 = AffinePoint::constant(nv, problem.start);
        let mut p1 = match problem.start_tangent {
            Some(t) => AffinePoint::constant(nv, problem.start + t),
            None => {
                next += 1;
                AffinePoint::variable(nv, 0)
            }
        };
        for i in 0..problem.total_segments() {
            let p2 = if problem.ends_at_goal(i) {
                AffinePoint::constant(nv, problem.goal)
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

    /// Gradient over z of a function whose gradient over segment i's control
    /// points is `g`.
    pub(super) fn pull_back(&self, i: usize, g: &[Vec2; 3]) -> Vec<f64> {
        let mut out = vec![0.0; 2 * self.nv];
        for (l, gl) in g.iter().enumerate() {
            for (k, a) in self.points[i][l].alpha.iter().enumerate() {
                out[2 * k] += a * gl.x;
                out[2 * k + 1] += a * gl.y;
            }
        }
        out
    }

    /// The affine point w_0 P0 + w_1 P1 + w_2 P2 of segment i.
    pub(super) fn combo(&self, i: usize, w: [f64; 3]) -> AffinePoint {
        let p = &self.points[i];
        AffinePoint::combine(&[(w[0], &p[0]), (w[1], &p[1]), (w[2], &p[2])])
    }
}

/// dB/dt at t as weights on (P0, P1, P2).
pub(super) fn derivative_weights(t: f64) -> [f64; 3] {
    [-2.0 * (1.0 - t), 2.0 * (1.0 - 2.0 * t), 2.0 * t]
}

/// The two SOC rows (b − A x) whose values are `sign`·p(z) + offset-part:
/// rows of −sign·alpha on the x and y columns, right-hand sides ±offset.
pub(super) fn point_rows(p: &AffinePoint, sign: f64) -> [(Vec<(usize, f64)>, f64); 2] {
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
pub(super) fn dot_coeffs<'p>(
    p: &'p AffinePoint,
    n: &Vec2,
) -> impl Iterator<Item = (usize, f64)> + 'p {
    let (nx, ny) = (n.x, n.y);
    p.alpha
        .iter()
        .enumerate()
        .flat_map(move |(k, a)| [(2 * k, a * nx), (2 * k + 1, a * ny)])
}

/// g·z for a gradient g over z: the first-order change of a linearised
/// function under a step, or its gradient's value at the iterate.
pub(super) fn dot(g: &[f64], z: &[f64]) -> f64 {
    g.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
}
