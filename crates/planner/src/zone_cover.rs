//! The guide's picture of the no-fly zones: discs that cover every zone's
//! boundary, so that the shortest-path guide, which routes around discs,
//! routes around polygons too.
//!
//! **Why discs cover the zone for the guide.** A straight leg from outside
//! the zones into a zone crosses a boundary edge. Every point of every
//! boundary edge lies strictly inside some disc (each edge is sampled at
//! step δ and every sample lies at least δ inside a disc, so every point of
//! the edge lies at least δ/2 inside one), so such a leg enters a disc's
//! interior and the guide refuses it. Edges that two pieces of one zone
//! share with opposite directions (a non-convex zone split into convex
//! pieces) are interior, and left uncovered.
//!
//! **Why the discs stick out by less than the bulge b.** Each disc has
//! centre c inside the zones and radius ρ + b, where ρ is c's distance to
//! the nearest boundary edge, so the disc of radius ρ about c lies inside the
//! zones. A point of the disc lies within ρ + b of c, hence within b of the
//! point at distance ρ from c on the way to it, which is in a zone. Deep
//! centres cover long chords of an edge (half-chord √(2ρb + b²)), so a long
//! edge needs a few large discs rather than many of radius b.
//!
//! The guide is a cost-to-go, not a constraint: the windows keep clear of
//! each polygon exactly (`scp::zones`), whatever these discs are.

use crate::bezier::Vec2;
use crate::guidance::Circle;
use crate::zone::NoFlyZone;
use std::cell::RefCell;
use std::collections::HashSet;

/// Least bulge, m: the discs must stick out of the zone by a positive
/// distance to cover its edges, and a smaller one needs more discs.
const MIN_BULGE: f64 = 1.0;

/// Deepest a disc's centre is placed, m: deeper centres cover longer chords,
/// but are more often cut short by the far side of the zone.
const MAX_DEPTH: f64 = 200.0;

/// Most discs a cover may hold. The guide routes around every pair of its
/// circles, so it could not route a cover this large within any window's
/// budget; a larger cover is not built (`zone_cover` is `None`) and the
/// windows keep clear of the zones by their exact clearance alone. Without
/// the bound a zone thousands of kilometres round, with a bulge of 1 m, would
/// take hundreds of thousands of discs and minutes to cover, past every
/// deadline.
pub const MAX_COVER_DISCS: usize = 4096;

/// A boundary edge: from `a` along unit `u` for `length`, zones to the left.
#[derive(Clone, Copy)]
struct BoundaryEdge {
    a: Vec2,
    u: Vec2,
    length: f64,
    bulge: f64,
}

impl BoundaryEdge {
    fn inward(&self) -> Vec2 {
        Vec2::new(-self.u.y, self.u.x)
    }

    fn distance_to(&self, p: Vec2) -> f64 {
        let t = (p - self.a).dot(&self.u).clamp(0.0, self.length);
        (self.a + self.u * t - p).norm()
    }

    /// Fewest discs that can cover this edge: none covers a chord longer
    /// than the one of the deepest disc, 2·√(2·MAX_DEPTH·b + b²).
    fn fewest_discs(&self) -> f64 {
        let b = self.bulge;
        self.length / (2.0 * (2.0 * MAX_DEPTH * b + b * b).sqrt())
    }
}

/// Discs covering the boundary of `zones`, each sticking out by less than
/// `max(zone margin + margin, 1 m)`: what the guide routes around; `None`
/// when that takes more than `MAX_COVER_DISCS`. The last answer is
/// remembered per thread, as every window of a mission asks again.
pub fn zone_cover(zones: &[NoFlyZone], margin: f64) -> Option<Vec<Circle>> {
    if zones.is_empty() {
        return Some(Vec::new());
    }
    type Key = (Vec<u64>, u64);
    thread_local! {
        static LAST: RefCell<Option<(Key, Option<Vec<Circle>>)>> = const { RefCell::new(None) };
    }
    let key: Key = (
        zones
            .iter()
            .flat_map(|z| {
                std::iter::once(z.margin.to_bits()).chain(
                    z.vertices()
                        .iter()
                        .flat_map(|v| [v.x.to_bits(), v.y.to_bits()]),
                )
            })
            .collect(),
        margin.to_bits(),
    );
    LAST.with(|last| {
        let mut last = last.borrow_mut();
        match last.as_ref().filter(|(k, _)| *k == key) {
            Some((_, discs)) => discs.clone(),
            None => last.insert((key, build(zones, margin))).1.clone(),
        }
    })
}

/// The cover, or `None` as soon as it is known to need more than
/// `MAX_COVER_DISCS`: at once from the edges' lengths when even the deepest
/// discs could not do, else when the count passes the bound.
fn build(zones: &[NoFlyZone], margin: f64) -> Option<Vec<Circle>> {
    let edges = boundary_edges(zones, margin);
    let fewest: f64 = edges.iter().map(BoundaryEdge::fewest_discs).sum();
    if fewest > MAX_COVER_DISCS as f64 {
        return None;
    }
    let mut discs = Vec::new();
    for e in &edges {
        cover_edge(e, zones, &edges, &mut discs)?;
    }
    Some(discs)
}

/// Every zone edge not shared, reversed, by another zone.
fn boundary_edges(zones: &[NoFlyZone], margin: f64) -> Vec<BoundaryEdge> {
    let key = |a: Vec2, b: Vec2| [a.x, a.y, b.x, b.y].map(f64::to_bits);
    let sides = |z: &NoFlyZone| {
        let v = z.vertices().to_vec();
        (0..v.len()).map(move |k| (v[k], v[(k + 1) % v.len()]))
    };
    let all: HashSet<[u64; 4]> = zones
        .iter()
        .flat_map(sides)
        .map(|(a, b)| key(a, b))
        .collect();
    let mut out = Vec::new();
    for z in zones {
        let bulge = (z.margin + margin).max(MIN_BULGE);
        for (a, b) in sides(z) {
            if all.contains(&key(b, a)) {
                continue;
            }
            let length = (b - a).norm();
            out.push(BoundaryEdge {
                a,
                u: (b - a) / length,
                length,
                bulge,
            });
        }
    }
    out
}

/// Adds discs until every sample of `e` lies at least δ = b/4 inside one;
/// `None` when that would take `discs` past `MAX_COVER_DISCS`.
fn cover_edge(
    e: &BoundaryEdge,
    zones: &[NoFlyZone],
    edges: &[BoundaryEdge],
    discs: &mut Vec<Circle>,
) -> Option<()> {
    let slack = 0.25 * e.bulge;
    let steps = (e.length / slack).ceil().max(1.0) as usize;
    let first_own = discs.len();
    let inside = |c: &Circle, p: Vec2| (p - c.center).norm() <= c.radius - slack;
    for s in 0..=steps {
        let p = e.a + e.u * (e.length * s as f64 / steps as f64);
        // The newest disc covers the run it was placed for; the others are
        // asked only when it does not (corners, where the previous edge's
        // discs may already reach).
        if discs.last().is_some_and(|c| inside(c, p)) || discs.iter().any(|c| inside(c, p)) {
            continue;
        }
        if discs.len() == MAX_COVER_DISCS {
            return None;
        }
        let disc = deepest_disc(e, p, zones, edges, slack);
        discs.push(disc);
    }
    debug_assert!(discs.len() >= first_own);
    Some(())
}

/// The deepest disc (of depths MAX_DEPTH, half that, …, 0) whose centre lies
/// inside the zones, ahead of `p` along the edge, and that holds `p` with
/// `slack` to spare. Depth 0 always succeeds: the disc of radius b at `p`.
fn deepest_disc(
    e: &BoundaryEdge,
    p: Vec2,
    zones: &[NoFlyZone],
    edges: &[BoundaryEdge],
    slack: f64,
) -> Circle {
    let mut depth = MAX_DEPTH;
    while depth > e.bulge {
        // p then lies `slack` inside the disc if the centre's distance ρ to
        // the boundary is `depth`, and the disc reaches 2·ahead along the edge.
        let reach = depth + e.bulge - slack;
        let ahead = 0.99 * (reach * reach - depth * depth).sqrt();
        let center = p + e.u * ahead + e.inward() * depth;
        if zones.iter().any(|z| z.contains(center)) {
            let rho = edges
                .iter()
                .map(|b| b.distance_to(center))
                .fold(f64::INFINITY, f64::min);
            let disc = Circle {
                center,
                radius: rho + e.bulge,
            };
            if (p - center).norm() <= disc.radius - slack {
                return disc;
            }
        }
        depth *= 0.5;
    }
    Circle {
        center: p,
        radius: e.bulge,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::{ObstacleId, ObstacleKind};

    fn zone(corners: &[[f64; 2]]) -> NoFlyZone {
        let id = ObstacleId {
            kind: ObstacleKind::NoFlyZone,
            index: 0,
        };
        NoFlyZone::new(corners.iter().map(|c| Vec2::new(c[0], c[1])).collect(), id).unwrap()
    }

    fn covered(discs: &[Circle], p: Vec2) -> bool {
        discs.iter().any(|c| (p - c.center).norm() < c.radius)
    }

    fn distance_to_zones(zones: &[NoFlyZone], p: Vec2) -> f64 {
        zones
            .iter()
            .map(|z| z.distance_to_point(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// Every boundary point is inside a disc, and no disc reaches more than
    /// the bulge beyond the zones (checked on dense samples of both).
    fn check_cover(zones: &[NoFlyZone], margin: f64, bulge: f64) -> usize {
        let discs = zone_cover(zones, margin).expect("a cover within the bound");
        for e in boundary_edges(zones, margin) {
            for s in 0..=2000 {
                let p = e.a + e.u * (e.length * s as f64 / 2000.0);
                assert!(covered(&discs, p), "boundary point {p:?} uncovered");
            }
        }
        for c in &discs {
            for s in 0..360 {
                let a = (s as f64).to_radians();
                let p = c.center + Vec2::new(a.cos(), a.sin()) * c.radius * 0.999_999;
                let d = distance_to_zones(zones, p);
                assert!(d <= bulge + 1e-9, "disc {c:?} sticks out by {d} > {bulge}");
            }
        }
        discs.len()
    }

    #[test]
    fn a_square_is_covered_by_few_discs_that_stick_out_by_at_most_the_bulge() {
        let square = zone(&[[0.0, 0.0], [400.0, 0.0], [400.0, 400.0], [0.0, 400.0]]);
        let n = check_cover(&[square], 0.0, MIN_BULGE);
        // Discs of radius b alone would need 1,600 / (2b · 3/4) ≈ 1,067.
        assert!(n < 200, "{n} discs");
    }

    #[test]
    fn a_margin_widens_the_bulge_and_thin_zones_are_covered_too() {
        let mut sliver = zone(&[[0.0, 0.0], [300.0, 0.0], [300.0, 3.0]]);
        sliver.margin = 2.0;
        check_cover(&[sliver], 0.5, 2.5);
    }

    #[test]
    fn an_edge_shared_by_two_pieces_is_left_uncovered() {
        // A square as two triangles sharing the diagonal (0,0)–(100,100).
        let a = zone(&[[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]);
        let b = zone(&[[0.0, 0.0], [100.0, 100.0], [0.0, 100.0]]);
        let zones = [a, b];
        check_cover(&zones, 0.0, MIN_BULGE);
        let edges = boundary_edges(&zones, 0.0);
        assert_eq!(edges.len(), 4);
        assert!(edges
            .iter()
            .all(|e| e.u.x.abs() < 1e-12 || e.u.y.abs() < 1e-12));
    }

    #[test]
    fn a_zone_too_long_to_cover_is_refused_at_once_from_its_edges() {
        // 4,000 km of boundary: even the deepest discs would need about 100,000.
        let vast = zone(&[[0.0, -1e6], [1e6, -1e6], [1e6, 1e6], [0.0, 1e6]]);
        let edges = boundary_edges(std::slice::from_ref(&vast), 0.0);
        assert!(edges.iter().map(BoundaryEdge::fewest_discs).sum::<f64>() > MAX_COVER_DISCS as f64);
        assert!(zone_cover(&[vast], 0.0).is_none());
    }

    #[test]
    fn a_cover_that_outgrows_the_bound_while_built_is_given_up() {
        // A thin sliver: no centre can lie deep inside it, so every disc has
        // the bulge's radius, far more than the deepest-disc estimate says.
        let long = 2.0 * MAX_COVER_DISCS as f64;
        let sliver = zone(&[[0.0, 0.0], [long, 0.0], [long, 0.5]]);
        let edges = boundary_edges(std::slice::from_ref(&sliver), 0.0);
        assert!(edges.iter().map(BoundaryEdge::fewest_discs).sum::<f64>() < MAX_COVER_DISCS as f64);
        assert!(zone_cover(&[sliver], 0.0).is_none());
        // The same shape a tenth as long is covered.
        let short = zone(&[[0.0, 0.0], [0.1 * long, 0.0], [0.1 * long, 0.5]]);
        check_cover(&[short], 0.0, MIN_BULGE);
    }
}
