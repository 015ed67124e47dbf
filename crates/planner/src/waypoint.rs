//! Waypoint routes: via points a mission passes in order before its goal,
//! each passed when the flown path comes within its acceptance radius.
//!
//! A mission flies each leg as it flies to a goal, with two differences.
//! While the next waypoint is out of the horizon's reach, windows head for
//! it along the guide but never land on it: an arrival window ends the
//! flight, and a fixed-wing aircraft flies on through a waypoint, so every
//! plan keeps its verified backup. Once it is within reach, windows head for
//! the point after it and must pass within the acceptance radius on the way
//! (`scp::via`): a point of the planned chain is kept inside the disc, which
//! is convex in the control points, so the constraint holds exactly at the
//! solution, not only to first order.

use crate::bezier::{QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point, PlanError};
use crate::horizon::{PlannerConfig, Segment};
use serde::{Deserialize, Serialize};

/// The acceptance radius of a waypoint that names none, m.
pub const DEFAULT_ACCEPTANCE_RADIUS: f64 = 5.0;

/// A via point of a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// [x, y], m.
    pub position: Vec2,
    /// Passed when the flown path comes this close, m; > 0.
    pub radius: f64,
}

impl Waypoint {
    /// Refuses a non-finite position and a radius that is not positive,
    /// naming `waypoints[index]`.
    pub fn validate(&self, index: usize) -> Result<(), PlanError> {
        let at = |leaf: &str| format!("waypoints[{index}].{leaf}");
        require_finite_point(|| at("position"), &self.position)?;
        require_finite(|| at("radius"), self.radius)?;
        if self.radius <= 0.0 {
            return Err(invalid(at("radius"), "must be > 0"));
        }
        Ok(())
    }

    /// Where `segment` passes it, as waypoint `index` of its route; `None`
    /// when it stays farther than the acceptance radius.
    pub fn passed_by(&self, segment: &Segment, index: usize) -> Option<WaypointPass> {
        let (distance, u) = closest_approach(&segment.curve, self.position);
        (distance <= self.radius).then_some(WaypointPass {
            index,
            time: segment.start_time + u * segment.duration,
            distance,
        })
    }

    /// Near enough, `distance_to_go` along the guide, for a window's planned
    /// segments to pass it: within three quarters of their longest reach.
    pub fn within_reach(&self, config: &PlannerConfig, distance_to_go: f64) -> bool {
        let reach = 0.75 * config.segments_per_window as f64 * config.limits.max_length;
        distance_to_go - self.radius <= reach
    }
}

/// The length of the polyline from `start` through `points`, m: a route's
/// straight-line length, which a step budget is sized by.
pub fn route_length(start: Vec2, points: impl Iterator<Item = Vec2>) -> f64 {
    let mut from = start;
    points
        .map(|p| {
            let leg = (p - from).norm();
            from = p;
            leg
        })
        .sum()
}

/// Where a mission passed one of its waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaypointPass {
    /// Its index in `waypoints`.
    pub index: usize,
    /// Mission time of the closest approach on the segment that passed it, s.
    pub time: f64,
    /// How close the flown path came, m (at most its radius).
    pub distance: f64,
}

/// The least distance from `curve` to `p`, and the parameter where it is
/// reached: the least of 64 samples, refined by golden-section search on
/// the bracket around it (|B(t) − p|² is a quartic in t with at most two
/// minima, so the bracket of the least sample holds the least one unless
/// two minima lie within 1/64 of each other, where they differ by less than
/// the refinement's tolerance).
pub fn closest_approach(curve: &QuadBezier, p: Vec2) -> (f64, f64) {
    const SAMPLES: usize = 64;
    let dist = |t: f64| (curve.point(t) - p).norm();
    let best = (0..=SAMPLES)
        .map(|k| k as f64 / SAMPLES as f64)
        .min_by(|a, b| dist(*a).total_cmp(&dist(*b)))
        .unwrap_or(0.0);
    let h = 1.0 / SAMPLES as f64;
    let (mut lo, mut hi) = ((best - h).max(0.0), (best + h).min(1.0));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if dist(a) < dist(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    let t = 0.5 * (lo + hi);
    let (d, t) = [(dist(t), t), (dist(best), best)]
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((dist(t), t));
    (d, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closest_approach_matches_a_dense_search() {
        let c = QuadBezier::new(
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 12.0),
            Vec2::new(20.0, 0.0),
        );
        for p in [
            Vec2::new(10.0, 3.0),
            Vec2::new(10.0, 9.0),
            Vec2::new(-5.0, 1.0),
            Vec2::new(25.0, -3.0),
            Vec2::new(4.0, 4.0),
        ] {
            let dense = (0..=200_000)
                .map(|k| (c.point(k as f64 / 200_000.0) - p).norm())
                .fold(f64::INFINITY, f64::min);
            let (d, t) = closest_approach(&c, p);
            assert!((d - dense).abs() < 1e-6, "{p:?}: {d} vs {dense}");
            assert!(((c.point(t) - p).norm() - d).abs() < 1e-12);
        }
    }

    #[test]
    fn a_bad_waypoint_is_refused_by_name() {
        let w = Waypoint {
            position: Vec2::new(1.0, f64::NAN),
            radius: 5.0,
        };
        let e = w.validate(2).unwrap_err().to_string();
        assert!(e.contains("waypoints[2].position"), "{e}");
        let w = Waypoint {
            position: Vec2::new(1.0, 2.0),
            radius: 0.0,
        };
        let e = w.validate(0).unwrap_err().to_string();
        assert!(e.contains("waypoints[0].radius"), "{e}");
    }
}
