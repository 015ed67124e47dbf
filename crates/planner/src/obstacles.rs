//! Circular obstacles, static or moving at a known constant velocity, and the
//! field of view that decides which of them a window considers.

use crate::bezier::{QuadBezier, Vec2};
use crate::error::{invalid, require_finite, require_finite_point};
use crate::keepout::Keepout;
use crate::zone::NoFlyZone;
use crate::PlanError;
use serde::{Deserialize, Serialize};

/// A circle whose centre moves as `center + velocity · t` in mission time t
/// (seconds). A static obstacle has zero velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Centre at mission time 0, m.
    pub center: Vec2,
    /// Radius including any uncertainty bound, m.
    pub radius: f64,
    /// Constant velocity, m/s.
    pub velocity: Vec2,
}

/// Which list an obstacle came from and where in it, for error messages and
/// per-obstacle reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObstacleId {
    /// The list it came from.
    pub kind: ObstacleKind,
    /// Its position in that list, from 0.
    pub index: usize,
}

/// The document list an obstacle was given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// `static_obstacles`: never moves.
    Static,
    /// `dynamic_obstacles`: moves at its constant velocity.
    Dynamic,
    /// `aircraft`: another aircraft of the fleet, along its planned flight.
    Aircraft,
    /// `trajectory_obstacles`: another aircraft's predicted flight.
    Trajectory,
    /// `no_fly_zones`: a convex polygon, never moves.
    NoFlyZone,
}

impl ObstacleId {
    /// The obstacle's document path, e.g. `static_obstacles[2]`, as error
    /// messages name it.
    pub fn field(&self) -> String {
        match self.kind {
            ObstacleKind::Static => format!("static_obstacles[{}]", self.index),
            ObstacleKind::Dynamic => format!("dynamic_obstacles[{}]", self.index),
            ObstacleKind::Aircraft => format!("aircraft[{}]", self.index),
            ObstacleKind::Trajectory => format!("trajectory_obstacles[{}]", self.index),
            ObstacleKind::NoFlyZone => format!("no_fly_zones[{}]", self.index),
        }
    }
}

impl Obstacle {
    /// A static obstacle (zero velocity).
    pub fn fixed(center: Vec2, radius: f64) -> Self {
        Obstacle {
            center,
            radius,
            velocity: Vec2::zeros(),
        }
    }

    /// An obstacle at `center` at mission time 0, moving at `velocity`, m/s.
    pub fn moving(center: Vec2, radius: f64, velocity: Vec2) -> Self {
        Obstacle {
            center,
            radius,
            velocity,
        }
    }

    /// Its velocity is exactly zero, whichever list it came from. Only such
    /// obstacles enter the shortest-path guide, and only they make a goal
    /// they cover invalid input.
    pub fn is_static(&self) -> bool {
        self.velocity == Vec2::zeros()
    }

    /// Centre at mission time `time` (s), m.
    pub fn position(&self, time: f64) -> Vec2 {
        self.center + self.velocity * time
    }

    /// The segment as seen from the obstacle's centre: R(t) = B(t) − c(t0 + tΔt).
    ///
    /// Why this is again a quadratic Bézier: c is affine in t, and an affine
    /// function written in the degree-2 Bernstein basis has control points
    /// c(0), c(½), c(1) (degree elevation: (1-t)c(0) + t c(1) =
    /// (1-t)² c(0) + 2(1-t)t (c(0)+c(1))/2 + t² c(1), and (c(0)+c(1))/2 = c(½)
    /// because c is affine). Subtracting term by term, R has control points
    /// P_k − c(k/2). Every property used for static circles (the convex hull,
    /// de Casteljau subdivision, the exact closest approach) therefore holds in
    /// the obstacle's moving frame: |R(t)| ≥ radius for all t means no contact.
    pub fn relative_curve(
        &self,
        segment: &QuadBezier,
        start_time: f64,
        duration: f64,
    ) -> QuadBezier {
        let c = |s: f64| self.position(start_time + s * duration);
        QuadBezier::new(
            segment.p[0] - c(0.0),
            segment.p[1] - c(0.5),
            segment.p[2] - c(1.0),
        )
    }

    /// Exact minimum distance between the segment and the circle's boundary
    /// over the segment's time span (negative inside).
    pub fn clearance(&self, segment: &QuadBezier, start_time: f64, duration: f64) -> f64 {
        self.relative_curve(segment, start_time, duration)
            .closest_to_origin()
            .0
            - self.radius
    }

    pub(crate) fn validate(&self, id: ObstacleId) -> Result<(), PlanError> {
        let at = |leaf: &str| format!("{}.{leaf}", id.field());
        require_finite_point(|| at("center"), &self.center)?;
        require_finite_point(|| at("velocity"), &self.velocity)?;
        require_finite(|| at("radius"), self.radius)?;
        if self.radius <= 0.0 {
            return Err(invalid(
                at("radius"),
                format!("must be > 0, got {}", self.radius),
            ));
        }
        Ok(())
    }
}

/// Every obstacle a plan must respect, static ones first, then the
/// keep-out discs that follow a track or grow (`keepout`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObstacleField {
    /// The obstacles, static ones first.
    pub obstacles: Vec<Obstacle>,
    /// Where each of `obstacles` came from, index for index (same length).
    pub ids: Vec<ObstacleId>,
    /// Other aircraft's flights, and movers whose radius grows.
    pub keepouts: Vec<Keepout>,
    /// Where each of `keepouts` came from, index for index.
    pub keepout_ids: Vec<ObstacleId>,
    /// Convex polygon no-fly zones.
    pub zones: Vec<NoFlyZone>,
    /// Where each of `zones` came from, index for index.
    pub zone_ids: Vec<ObstacleId>,
}

impl ObstacleField {
    /// The field of both lists, ids in document order; a static obstacle's
    /// velocity is set to zero whatever it carried.
    pub fn new(static_obstacles: &[Obstacle], dynamic_obstacles: &[Obstacle]) -> Self {
        let mut field = ObstacleField::default();
        for (i, o) in static_obstacles.iter().enumerate() {
            field.obstacles.push(Obstacle::fixed(o.center, o.radius));
            field.ids.push(ObstacleId {
                kind: ObstacleKind::Static,
                index: i,
            });
        }
        for (i, o) in dynamic_obstacles.iter().enumerate() {
            field.obstacles.push(*o);
            field.ids.push(ObstacleId {
                kind: ObstacleKind::Dynamic,
                index: i,
            });
        }
        field
    }

    /// Adds a keep-out disc, named by `id` in reports and errors.
    pub fn push_keepout(&mut self, keepout: Keepout, id: ObstacleId) {
        self.keepouts.push(keepout);
        self.keepout_ids.push(id);
    }

    /// Adds a no-fly zone, named by `id` in reports and errors.
    pub fn push_zone(&mut self, zone: NoFlyZone, id: ObstacleId) {
        self.zones.push(zone);
        self.zone_ids.push(id);
    }

    /// Number of obstacles, static and moving, keep-out discs and no-fly
    /// zones included.
    pub fn len(&self) -> usize {
        self.obstacles.len() + self.keepouts.len() + self.zones.len()
    }

    /// The field holds no obstacle.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub(crate) fn validate(&self) -> Result<(), PlanError> {
        for (o, id) in self.obstacles.iter().zip(&self.ids) {
            o.validate(*id)?;
        }
        for (k, id) in self.keepouts.iter().zip(&self.keepout_ids) {
            k.validate(*id)?;
        }
        for (z, id) in self.zones.iter().zip(&self.zone_ids) {
            z.validate(*id)?;
        }
        Ok(())
    }

    /// Refuses a flight off the grid of a window planned from `time` with
    /// segments of `dt` (see `Keepout::validate_grid`).
    pub(crate) fn validate_grid(&self, time: f64, dt: f64) -> Result<(), PlanError> {
        for (k, id) in self.keepouts.iter().zip(&self.keepout_ids) {
            k.validate_grid(*id, time, dt)?;
        }
        Ok(())
    }

    /// The obstacles a window starting at `position` and `time` can see: those
    /// whose boundary comes within `range` of the position at some moment of
    /// the window's `horizon` seconds (for a static one, at its only place).
    /// Each is inflated by `margin`.
    pub fn in_view(
        &self,
        position: Vec2,
        time: f64,
        horizon: f64,
        range: f64,
        margin: f64,
    ) -> ObstacleField {
        let mut view = ObstacleField::default();
        for (o, id) in self.obstacles.iter().zip(&self.ids) {
            let rel = o.position(time) - position;
            // Closest approach of the centre to `position` over [0, horizon].
            let vv = o.velocity.norm_squared();
            let s = if vv > 0.0 {
                (-rel.dot(&o.velocity) / vv).clamp(0.0, horizon)
            } else {
                0.0
            };
            let d = (rel + o.velocity * s).norm() - o.radius;
            if d <= range {
                let mut inflated = *o;
                inflated.radius += margin;
                view.obstacles.push(inflated);
                view.ids.push(*id);
            }
        }
        for (k, id) in self.keepouts.iter().zip(&self.keepout_ids) {
            if k.comes_within(position, time, time + horizon, range) {
                view.push_keepout(k.inflated(margin), *id);
            }
        }
        for (z, id) in self.zones.iter().zip(&self.zone_ids) {
            if z.distance_to_point(position) - z.margin <= range {
                view.push_zone(z.inflated(margin), *id);
            }
        }
        view
    }

    /// The first obstacle that covers `point` at `time`, if any.
    pub fn covering(&self, point: Vec2, time: f64) -> Option<ObstacleId> {
        let circle = self
            .obstacles
            .iter()
            .zip(&self.ids)
            .find(|(o, _)| (o.position(time) - point).norm() <= o.radius)
            .map(|(_, id)| *id);
        let zone = || {
            self.zones
                .iter()
                .zip(&self.zone_ids)
                .find(|(z, _)| z.distance_to_point(point) <= z.margin)
                .map(|(_, id)| *id)
        };
        circle.or_else(zone).or_else(|| {
            self.keepouts
                .iter()
                .zip(&self.keepout_ids)
                .find(|(k, _)| {
                    k.centre_at(time)
                        .is_some_and(|c| (c - point).norm() <= k.radius_at(time))
                })
                .map(|(_, id)| *id)
        })
    }

    /// The static circle (grown by `margin`) or zone that covers the whole
    /// disc of `radius` about `point`: nothing outside them lies within
    /// `radius` of `point`.
    pub fn static_cover(&self, point: Vec2, radius: f64, margin: f64) -> Option<ObstacleId> {
        let circle = self
            .obstacles
            .iter()
            .zip(&self.ids)
            .find(|(o, _)| o.is_static() && (o.center - point).norm() + radius <= o.radius + margin)
            .map(|(_, id)| *id);
        circle.or_else(|| {
            self.zones
                .iter()
                .zip(&self.zone_ids)
                .find(|(z, _)| z.contains(point) && z.depth(point) >= radius)
                .map(|(_, id)| *id)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The relative curve's exact clearance equals a brute-force search
        /// over the true time-varying distance, so a moving obstacle is handled
        /// exactly as the comment on `relative_curve` claims.
        #[test]
        fn moving_frame_clearance_matches_brute_force(
            px in proptest::collection::vec(-20.0..20.0f64, 6),
            cx in -20.0..20.0f64, cy in -20.0..20.0f64,
            vx in -8.0..8.0f64, vy in -8.0..8.0f64, t0 in 0.0..10.0f64, dt in 0.5..2.0f64,
        ) {
            let seg = QuadBezier::new(
                Vec2::new(px[0], px[1]), Vec2::new(px[2], px[3]), Vec2::new(px[4], px[5]));
            let o = Obstacle::moving(Vec2::new(cx, cy), 3.0, Vec2::new(vx, vy));
            let exact = o.clearance(&seg, t0, dt);
            // Brute force on the squared distance (smooth even where the curve
            // passes through the centre), on nested grids around the best sample.
            let sq = |s: f64| (seg.point(s) - o.position(t0 + s * dt)).norm_squared();
            let (mut lo, mut hi, mut best) = (0.0f64, 1.0f64, 0.0f64);
            for _ in 0..4 {
                let n = 2000;
                let mut best_sq = f64::INFINITY;
                for i in 0..=n {
                    let s = lo + (hi - lo) * i as f64 / n as f64;
                    if sq(s) < best_sq {
                        best_sq = sq(s);
                        best = s;
                    }
                }
                let h = 2.0 * (hi - lo) / n as f64;
                (lo, hi) = ((best - h).max(0.0), (best + h).min(1.0));
            }
            let brute = sq(best).sqrt() - 3.0;
            prop_assert!(exact <= brute + 1e-12);
            prop_assert!(brute - exact < 1e-3);
        }
    }

    #[test]
    fn field_of_view_sees_a_moving_obstacle_that_will_approach() {
        let far = Obstacle::moving(Vec2::new(80.0, 0.0), 5.0, Vec2::new(-20.0, 0.0));
        let field = ObstacleField::new(&[], &[far]);
        assert_eq!(field.in_view(Vec2::zeros(), 0.0, 0.1, 45.0, 0.0).len(), 0);
        assert_eq!(field.in_view(Vec2::zeros(), 0.0, 3.0, 45.0, 0.0).len(), 1);
    }
}
