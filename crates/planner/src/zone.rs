//! Convex polygon no-fly zones, and the exact distance of a quadratic
//! Bézier from one.
//!
//! **Why the distance is exact.** Take a segment [a, b] of the polygon's
//! boundary, with unit direction u and unit normal n, and a curve B(s),
//! s ∈ [0, 1]. The least distance between the two is reached at some pair
//! (s, τ). Either one of them is an end (s ∈ {0, 1}: a point-to-segment
//! distance; τ at a or b: a point-to-curve distance, the cubic of
//! `QuadBezier::closest_to_origin`), or both are interior. Then B(s) − P(τ)
//! is perpendicular to u and to B'(s), so it lies along n and n·B'(s) = 0,
//! which is linear in s; or the distance is 0 and n·(B(s) − a) = 0, a
//! quadratic. Every candidate is therefore found in closed form, and the
//! least over them is the distance. A curve meets the polygon if it crosses
//! its boundary (a root of that quadratic on the segment) or starts inside,
//! and then its clearance is negative. Away from the polygon its clearance
//! is the least distance over the boundary's segments.
//!
//! The SCP keeps each de Casteljau sub-curve's hull (a triangle) beyond a
//! line: n·q ≥ max over the polygon's vertices of n·v, plus the margin, for
//! each of the hull's corners q. At the iterate, n is the direction of the
//! closest points of the hull and the polygon when they are apart, and
//! otherwise the separating-axis candidate (an edge normal of either) that
//! they overlap along least. The line then runs through the polygon's
//! vertex farthest along n: it is one of the polygon's edges or a line
//! through one of its vertices.

use crate::bezier::{cross, QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point};
use crate::obstacles::ObstacleId;
use crate::PlanError;

/// A convex polygon the path must keep `margin` metres from.
#[derive(Debug, Clone, PartialEq)]
pub struct NoFlyZone {
    /// Corners in counter-clockwise order, none repeated, strictly convex.
    vertices: Vec<Vec2>,
    /// Least distance the path must keep from the polygon, m.
    pub margin: f64,
}

/// Pieces of the polygon's boundary: (start, unit direction, length, unit
/// outward normal).
struct Edge {
    a: Vec2,
    u: Vec2,
    length: f64,
    n: Vec2,
}

impl NoFlyZone {
    /// A zone from its corners, in either winding. Refuses fewer than three
    /// corners, non-finite ones, repeated or collinear ones, and a polygon
    /// that is not convex, naming `id`'s field.
    pub fn new(vertices: Vec<Vec2>, id: ObstacleId) -> Result<Self, PlanError> {
        let zone = NoFlyZone::unvalidated(vertices);
        zone.validate(id)?;
        Ok(zone)
    }

    /// A zone from its corners, turned counter-clockwise if they were
    /// given clockwise, not yet checked: `validate` refuses it if it is not
    /// a convex polygon (every window validates its field).
    pub(crate) fn unvalidated(mut vertices: Vec<Vec2>) -> Self {
        let n = vertices.len();
        let area: f64 = (0..n)
            .map(|k| cross(&vertices[k], &vertices[(k + 1) % n]))
            .sum();
        if area < 0.0 {
            vertices.reverse();
        }
        NoFlyZone {
            vertices,
            margin: 0.0,
        }
    }

    /// Refuses fewer than three corners, non-finite ones, repeated or
    /// collinear ones, a polygon that is not convex and a margin that is
    /// not finite, naming `id`'s field.
    pub(crate) fn validate(&self, id: ObstacleId) -> Result<(), PlanError> {
        let vertices = &self.vertices;
        let at = |leaf: &str| format!("{}.{leaf}", id.field());
        require_finite(|| at("margin"), self.margin)?;
        for (k, v) in vertices.iter().enumerate() {
            require_finite_point(|| at(&format!("vertices[{k}]")), v)?;
        }
        let n = vertices.len();
        if n < 3 {
            return Err(invalid(
                at("vertices"),
                "a polygon needs at least 3 corners",
            ));
        }
        let turn = |k: usize| {
            let (a, b, c) = (vertices[k], vertices[(k + 1) % n], vertices[(k + 2) % n]);
            cross(&(b - a), &(c - b))
        };
        let scale = vertices.iter().map(|v| v.amax()).fold(1.0, f64::max);
        let turns: Vec<f64> = (0..n).map(turn).collect();
        let flat = turns.iter().any(|t| t.abs() <= 1e-12 * scale * scale);
        let mixed = turns.iter().any(|t| *t > 0.0) && turns.iter().any(|t| *t < 0.0);
        // A simple convex polygon turns the same way at every corner and
        // goes round once (its corner turns sum to one full turn).
        let winding: f64 = (0..n)
            .map(|k| {
                let (a, b, c) = (vertices[k], vertices[(k + 1) % n], vertices[(k + 2) % n]);
                let (d1, d2) = (b - a, c - b);
                cross(&d1, &d2).atan2(d1.dot(&d2))
            })
            .sum();
        if flat || mixed || (winding.abs() - std::f64::consts::TAU).abs() > 1e-6 {
            return Err(invalid(
                at("vertices"),
                "must be a convex polygon: corners in order, none repeated or collinear (split a non-convex zone into convex pieces)",
            ));
        }
        Ok(())
    }

    /// The corners, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// The same zone with `margin` more to keep.
    pub fn inflated(&self, margin: f64) -> Self {
        NoFlyZone {
            vertices: self.vertices.clone(),
            margin: self.margin + margin,
        }
    }

    fn edges(&self) -> impl Iterator<Item = Edge> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |k| {
            let (a, b) = (self.vertices[k], self.vertices[(k + 1) % n]);
            let d = b - a;
            let length = d.norm();
            let u = d / length;
            Edge {
                a,
                u,
                length,
                n: Vec2::new(u.y, -u.x),
            }
        })
    }

    /// The corner farthest along `n`, and how far.
    pub fn support(&self, n: Vec2) -> (Vec2, f64) {
        self.vertices.iter().map(|v| (*v, n.dot(v))).fold(
            (self.vertices[0], f64::NEG_INFINITY),
            |best, x| {
                if x.1 > best.1 {
                    x
                } else {
                    best
                }
            },
        )
    }

    /// `p` lies strictly inside the polygon.
    pub fn contains(&self, p: Vec2) -> bool {
        self.depth(p) > 0.0
    }

    /// How deep `p` lies inside: the least distance to an edge's line,
    /// positive inside, negative outside.
    pub fn depth(&self, p: Vec2) -> f64 {
        self.edges()
            .map(|e| -e.n.dot(&(p - e.a)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance from `p` to the polygon, 0 inside.
    pub fn distance_to_point(&self, p: Vec2) -> f64 {
        if self.depth(p) >= 0.0 {
            return 0.0;
        }
        self.edges()
            .map(|e| point_to_segment(p, &e))
            .fold(f64::INFINITY, f64::min)
    }

    /// The exact least distance from the curve to the polygon, less the
    /// margin; negative when the curve comes within the margin, and below
    /// −margin when it enters the polygon (the module comment's proof).
    pub fn clearance(&self, c: &QuadBezier) -> f64 {
        let mut least = f64::INFINITY;
        for e in self.edges() {
            match curve_to_segment(c, &e) {
                Some(d) => least = least.min(d),
                None => return -self.margin - self.deepest(c),
            }
        }
        if self.depth(c.p[0]) > 0.0 {
            return -self.margin - self.deepest(c);
        }
        least - self.margin
    }

    /// How deep a curve that enters the polygon goes, by samples; at least
    /// a hair, so that its clearance is below −margin whatever the samples.
    fn deepest(&self, c: &QuadBezier) -> f64 {
        (0..=32)
            .map(|k| self.depth(c.point(k as f64 / 32.0)))
            .fold(1e-12, f64::max)
    }

    /// The line the SCP keeps a sub-curve's hull `hull` beyond: its unit
    /// normal (pointing from the polygon to the hull) and the corner it runs
    /// through, with the hull's separation along it (negative when they
    /// overlap).
    pub(crate) fn separating_line(&self, hull: &[Vec2; 3]) -> (Vec2, Vec2, f64) {
        let separation = |n: Vec2| {
            let low = hull.iter().map(|q| n.dot(q)).fold(f64::INFINITY, f64::min);
            low - self.support(n).1
        };
        if let Some((p, q)) = self.closest_to_triangle(hull) {
            let d = q - p;
            if d.norm() > 1e-9 {
                let n = d / d.norm();
                return (n, self.support(n).0, separation(n));
            }
        }
        let hull_normals = (0..3).filter_map(|k| {
            let d = hull[(k + 1) % 3] - hull[k];
            (d.norm() > 1e-12).then(|| Vec2::new(d.y, -d.x) / d.norm())
        });
        let candidates = self
            .edges()
            .map(|e| e.n)
            .chain(hull_normals.flat_map(|n| [n, -n]));
        let best = candidates.map(|n| (n, separation(n))).fold(
            (Vec2::new(1.0, 0.0), f64::NEG_INFINITY),
            |b, x| {
                if x.1 > b.1 {
                    x
                } else {
                    b
                }
            },
        );
        (best.0, self.support(best.0).0, best.1)
    }

    /// The closest points (on the polygon, on the triangle) when they do
    /// not overlap: the nearest of every corner of one to every edge of the
    /// other.
    fn closest_to_triangle(&self, t: &[Vec2; 3]) -> Option<(Vec2, Vec2)> {
        let inside_triangle = |p: Vec2| {
            let s: Vec<f64> = (0..3)
                .map(|k| cross(&(t[(k + 1) % 3] - t[k]), &(p - t[k])))
                .collect();
            s.iter().all(|x| *x >= 0.0) || s.iter().all(|x| *x <= 0.0)
        };
        let area = cross(&(t[1] - t[0]), &(t[2] - t[0])).abs();
        if t.iter().any(|q| self.depth(*q) >= 0.0)
            || (area > 1e-12 && self.vertices.iter().any(|v| inside_triangle(*v)))
        {
            return None;
        }
        let mut best: Option<(f64, Vec2, Vec2)> = None;
        let mut offer = |p: Vec2, q: Vec2| {
            let d = (q - p).norm();
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, p, q));
            }
        };
        for e in self.edges() {
            for q in t {
                offer(nearest_on_segment(*q, e.a, e.a + e.u * e.length), *q);
            }
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            for v in &self.vertices {
                offer(*v, nearest_on_segment(*v, a, b));
            }
        }
        best.map(|(_, p, q)| (p, q))
    }
}

fn nearest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> Vec2 {
    let d = b - a;
    let dd = d.norm_squared();
    if dd == 0.0 {
        return a;
    }
    a + d * ((p - a).dot(&d) / dd).clamp(0.0, 1.0)
}

fn point_to_segment(p: Vec2, e: &Edge) -> f64 {
    (p - nearest_on_segment(p, e.a, e.a + e.u * e.length)).norm()
}

/// Roots of a s² + b s + c in [0, 1].
fn unit_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    let roots = if a.abs() <= 1e-14 * scale {
        if b.abs() <= 1e-14 * scale {
            Vec::new()
        } else {
            vec![-c / b]
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            Vec::new()
        } else {
            // The stable pair: no cancellation between −b and √disc.
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            if q == 0.0 {
                vec![0.0]
            } else {
                vec![q / a, c / q]
            }
        }
    };
    roots
        .into_iter()
        .filter(|s| (0.0..=1.0).contains(s))
        .collect()
}

/// The least distance between curve `c` and edge `e`; `None` when the curve
/// crosses (or touches) the edge.
fn curve_to_segment(c: &QuadBezier, e: &Edge) -> Option<f64> {
    let along = |p: Vec2| e.u.dot(&(p - e.a));
    let on_edge = |p: Vec2| (0.0..=e.length).contains(&along(p));
    // n·(B(s) − a) = A s² + B s + C.
    let (p0, p1, p2) = (c.p[0], c.p[1], c.p[2]);
    let qa = e.n.dot(&(p0 - p1 * 2.0 + p2));
    let qb = 2.0 * e.n.dot(&(p1 - p0));
    let qc = e.n.dot(&(p0 - e.a));
    if unit_roots(qa, qb, qc)
        .into_iter()
        .any(|s| on_edge(c.point(s)))
    {
        return None;
    }
    let b = e.a + e.u * e.length;
    let mut least = point_to_segment(p0, e).min(point_to_segment(p2, e));
    for corner in [e.a, b] {
        let rel = QuadBezier::new(p0 - corner, p1 - corner, p2 - corner);
        least = least.min(rel.closest_to_origin().0);
    }
    // n·B'(s) = 2 A s + B = 0: where the curve runs parallel to the edge.
    if qa.abs() > 0.0 {
        let s = -qb / (2.0 * qa);
        if (0.0..=1.0).contains(&s) && on_edge(c.point(s)) {
            least = least.min((qa * s * s + qb * s + qc).abs());
        }
    }
    Some(least)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::ObstacleKind;
    use proptest::prelude::*;

    fn id() -> ObstacleId {
        ObstacleId {
            kind: ObstacleKind::NoFlyZone,
            index: 0,
        }
    }

    fn square() -> NoFlyZone {
        let v = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)];
        NoFlyZone::new(v.iter().map(|&(x, y)| Vec2::new(x, y)).collect(), id()).unwrap()
    }

    /// Distance from a point to the polygon's region (0 inside) by brute
    /// force: the boundary sampled finely.
    fn brute_distance(z: &NoFlyZone, c: &QuadBezier) -> f64 {
        let v = z.vertices();
        let boundary: Vec<Vec2> = (0..v.len())
            .flat_map(|k| {
                let (a, b) = (v[k], v[(k + 1) % v.len()]);
                (0..400).map(move |j| a + (b - a) * (j as f64 / 400.0))
            })
            .collect();
        (0..=2000)
            .map(|k| {
                let p = c.point(k as f64 / 2000.0);
                if z.depth(p) >= 0.0 {
                    return 0.0;
                }
                boundary
                    .iter()
                    .map(|q| (p - q).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_polygon_that_is_not_convex_or_has_too_few_corners_is_refused() {
        let pts = |v: &[(f64, f64)]| v.iter().map(|&(x, y)| Vec2::new(x, y)).collect::<Vec<_>>();
        let dart = pts(&[(0.0, 0.0), (10.0, 0.0), (3.0, 3.0), (0.0, 10.0)]);
        let bowtie = pts(&[(0.0, 0.0), (10.0, 10.0), (10.0, 0.0), (0.0, 10.0)]);
        for bad in [dart, bowtie, pts(&[(0.0, 0.0), (1.0, 1.0)])] {
            let e = NoFlyZone::new(bad, id()).unwrap_err();
            assert!(
                matches!(&e, PlanError::InvalidInput { field, .. } if field == "no_fly_zones[0].vertices"),
                "{e}"
            );
        }
        // Clockwise is accepted and stored counter-clockwise.
        let cw =
            NoFlyZone::new(pts(&[(0.0, 0.0), (0.0, 5.0), (5.0, 5.0), (5.0, 0.0)]), id()).unwrap();
        assert!(
            cross(
                &(cw.vertices[1] - cw.vertices[0]),
                &(cw.vertices[2] - cw.vertices[1])
            ) > 0.0
        );
    }

    #[test]
    fn a_curve_through_the_zone_or_starting_inside_has_negative_clearance() {
        let z = square();
        let through = QuadBezier::new(
            Vec2::new(-5.0, 5.0),
            Vec2::new(5.0, 5.0),
            Vec2::new(15.0, 5.0),
        );
        let inside = QuadBezier::new(
            Vec2::new(2.0, 2.0),
            Vec2::new(4.0, 3.0),
            Vec2::new(6.0, 2.0),
        );
        let past = QuadBezier::new(
            Vec2::new(-5.0, 12.0),
            Vec2::new(5.0, 12.0),
            Vec2::new(15.0, 12.0),
        );
        assert!(z.clearance(&through) < 0.0);
        assert!(z.clearance(&inside) < 0.0);
        assert!((z.clearance(&past) - 2.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn clearance_matches_brute_force(
            ax in -30.0..30.0f64, ay in -30.0..30.0f64,
            bx in -30.0..30.0f64, by in -30.0..30.0f64,
            cx in -30.0..30.0f64, cy in -30.0..30.0f64,
            sides in 3usize..8, r in 2.0..12.0f64, phase in 0.0..std::f64::consts::TAU,
        ) {
            let v = (0..sides)
                .map(|k| {
                    let a = phase + std::f64::consts::TAU * k as f64 / sides as f64;
                    Vec2::new(r * a.cos(), 0.6 * r * a.sin())
                })
                .collect();
            let z = NoFlyZone::new(v, id()).unwrap();
            let c = QuadBezier::new(Vec2::new(ax, ay), Vec2::new(bx, by), Vec2::new(cx, cy));
            let exact = z.clearance(&c);
            let brute = brute_distance(&z, &c);
            if brute > 0.1 {
                // Samples only ever overestimate the least distance.
                prop_assert!(exact <= brute + 1e-9, "{exact} vs {brute}");
                prop_assert!(exact >= brute - 0.1, "{exact} vs {brute}");
            } else if brute == 0.0 {
                prop_assert!(exact < 0.0 || exact < 1e-9, "{exact}");
            }
        }

        #[test]
        fn the_separating_line_keeps_the_polygon_on_its_far_side(
            ax in -30.0..30.0f64, ay in -30.0..30.0f64,
            bx in -30.0..30.0f64, by in -30.0..30.0f64,
            cx in -30.0..30.0f64, cy in -30.0..30.0f64,
        ) {
            let z = square();
            let hull = [Vec2::new(ax, ay), Vec2::new(bx, by), Vec2::new(cx, cy)];
            let (n, corner, sep) = z.separating_line(&hull);
            prop_assert!((n.norm() - 1.0).abs() < 1e-9);
            for v in z.vertices() {
                prop_assert!(n.dot(&(v - corner)) <= 1e-9);
            }
            let low = hull.iter().map(|q| n.dot(&(q - corner))).fold(f64::INFINITY, f64::min);
            prop_assert!((low - sep).abs() < 1e-9);
        }
    }
}
