//! An independent dense verifier for the tests. It shares no code with the
//! planner's constraints or its exact check: positions, tangents and
//! curvature (and instantaneous speed, when the limits bound it) come from
//! the Bernstein form evaluated here, at 400 samples per segment, and static clearance from a fine golden-section refinement.

#![allow(dead_code)]

use planner::horizon::Segment;
use planner::{Limits, Obstacle};

pub struct Report {
    pub violations: Vec<String>,
    pub min_clearance: f64,
}

const SAMPLES: usize = 400;

fn eval(p: &[[f64; 2]; 3], t: f64) -> [f64; 2] {
    let s = 1.0 - t;
    [
        s * s * p[0][0] + 2.0 * s * t * p[1][0] + t * t * p[2][0],
        s * s * p[0][1] + 2.0 * s * t * p[1][1] + t * t * p[2][1],
    ]
}

fn tangent(p: &[[f64; 2]; 3], t: f64) -> [f64; 2] {
    [
        2.0 * (1.0 - t) * (p[1][0] - p[0][0]) + 2.0 * t * (p[2][0] - p[1][0]),
        2.0 * (1.0 - t) * (p[1][1] - p[0][1]) + 2.0 * t * (p[2][1] - p[1][1]),
    ]
}

fn norm(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

fn pts(s: &Segment) -> [[f64; 2]; 3] {
    s.curve.p.map(|q| [q.x, q.y])
}

/// Checks every segment: dense clearance (with local refinement around the
/// closest sample), polyline length, sampled curvature, C0/C1 joints.
pub fn verify(
    segments: &[Segment],
    obstacles: &[Obstacle],
    limits: &Limits,
    allow_short_last: bool,
) -> Report {
    let mut violations = Vec::new();
    let mut min_clearance = f64::INFINITY;
    for (i, s) in segments.iter().enumerate() {
        let p = pts(s);
        let dt = s.duration;
        // Length by a fine polyline (an under-estimate by O(h²)).
        let mut len = 0.0;
        let mut prev = eval(&p, 0.0);
        let mut kmax: f64 = 0.0;
        for k in 1..=SAMPLES * 10 {
            let t = k as f64 / (SAMPLES * 10) as f64;
            let q = eval(&p, t);
            len += norm([q[0] - prev[0], q[1] - prev[1]]);
            prev = q;
        }
        let (mut vmin, mut vmax) = (f64::INFINITY, 0.0f64);
        for k in 0..=SAMPLES {
            let t = k as f64 / SAMPLES as f64;
            let d1 = tangent(&p, t);
            vmin = vmin.min(norm(d1) / dt);
            vmax = vmax.max(norm(d1) / dt);
            let d2 = [
                2.0 * (p[2][0] - 2.0 * p[1][0] + p[0][0]),
                2.0 * (p[2][1] - 2.0 * p[1][1] + p[0][1]),
            ];
            let n = norm(d1);
            let kappa = if n < 1e-12 {
                f64::INFINITY
            } else {
                (d1[0] * d2[1] - d1[1] * d2[0]).abs() / n.powi(3)
            };
            kmax = kmax.max(kappa);
        }
        let last = i + 1 == segments.len();
        if len < limits.min_length - 1e-6 && !(allow_short_last && last) {
            violations.push(format!(
                "segment {i}: length {len:.6} < {}",
                limits.min_length
            ));
        }
        if len > limits.max_length + 1e-6 {
            violations.push(format!(
                "segment {i}: length {len:.6} > {}",
                limits.max_length
            ));
        }
        if limits.instantaneous_speed_limits {
            let (lo, hi) = (limits.min_length / dt, limits.max_length / dt);
            if vmax > hi * (1.0 + 1e-6) {
                violations.push(format!("segment {i}: speed {vmax:.4} > {hi}"));
            }
            if vmin < lo * (1.0 - 1e-6) && !(allow_short_last && last) {
                violations.push(format!("segment {i}: speed {vmin:.4} < {lo}"));
            }
        }
        if kmax * limits.min_turn_radius > 1.0 + 1e-6 {
            violations.push(format!(
                "segment {i}: turn radius {:.4} < {}",
                1.0 / kmax,
                limits.min_turn_radius
            ));
        }
        for (j, o) in obstacles.iter().enumerate() {
            let dist = |t: f64| {
                let q = eval(&p, t);
                let c = o.position(s.start_time + t * dt);
                norm([q[0] - c.x, q[1] - c.y]) - o.radius
            };
            let (mut best_t, mut best) = (0.0, f64::INFINITY);
            for k in 0..=SAMPLES {
                let t = k as f64 / SAMPLES as f64;
                let d = dist(t);
                if d < best {
                    best = d;
                    best_t = t;
                }
            }
            // Refine between the neighbouring samples (golden section).
            let (mut lo, mut hi) = (
                (best_t - 1.0 / SAMPLES as f64).max(0.0),
                (best_t + 1.0 / SAMPLES as f64).min(1.0),
            );
            let g = 0.618_033_988_749_895;
            for _ in 0..60 {
                let a = hi - g * (hi - lo);
                let b = lo + g * (hi - lo);
                if dist(a) < dist(b) {
                    hi = b;
                } else {
                    lo = a;
                }
            }
            best = best.min(dist(0.5 * (lo + hi)));
            min_clearance = min_clearance.min(best);
            if best < -1e-9 {
                violations.push(format!(
                    "segment {i}: enters obstacle {j} by {:.6} m",
                    -best
                ));
            }
        }
        if i > 0 {
            let q = pts(&segments[i - 1]);
            let gap = norm([q[2][0] - p[0][0], q[2][1] - p[0][1]]);
            let t_prev = tangent(&q, 1.0);
            let t_here = tangent(&p, 0.0);
            let c1 = norm([t_prev[0] - t_here[0], t_prev[1] - t_here[1]]);
            if gap > 1e-9 || c1 > 1e-6 {
                violations.push(format!(
                    "joint {i}: gap {gap:.3e}, tangent mismatch {c1:.3e}"
                ));
            }
        }
    }
    Report {
        violations,
        min_clearance,
    }
}
