//! Flight limits: segment duration, segment length (hence speed) and turn
//! radius.

use serde::{Deserialize, Serialize};

/// Paper defaults: Δt = 1 s, ℓ ∈ [10, 15] m, r_turn = 5 m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Δt, the time to fly one segment, s.
    pub segment_time: f64,
    /// ℓ_min, the shortest arc length of a segment, m (sets V_min = ℓ_min/Δt).
    pub min_length: f64,
    /// ℓ_max, the longest arc length of a segment, m (sets V_max = ℓ_max/Δt).
    pub max_length: f64,
    /// The smallest turn radius anywhere on the path, m.
    pub min_turn_radius: f64,
    /// Also bound the instantaneous speed |B'(t)|/Δt to [V_min, V_max] along
    /// every segment, not only its mean. On by default; the paper bounds only
    /// the mean (false), and the paper reproductions use that.
    pub instantaneous_speed_limits: bool,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            segment_time: 1.0,
            min_length: 10.0,
            max_length: 15.0,
            min_turn_radius: 5.0,
            instantaneous_speed_limits: true,
        }
    }
}

impl Limits {
    /// V_min = ℓ_min/Δt, m/s: the mean speed of the shortest segment.
    pub fn min_speed(&self) -> f64 {
        self.min_length / self.segment_time
    }

    /// V_max = ℓ_max/Δt, m/s: the mean speed of the longest segment.
    pub fn max_speed(&self) -> f64 {
        self.max_length / self.segment_time
    }

    /// The radius of a holding circle the aircraft can fly with segments of
    /// ℓ_min: a quadratic Bézier spanning an arc of angle θ = ℓ/R between
    /// tangents has peak curvature 1/(R cos(θ/2)), so R cos(ℓ_min/2R) must
    /// reach r_turn; 5% more leaves a little room to change speed on the way in.
    pub fn loiter_radius(&self) -> f64 {
        let r = self.min_turn_radius;
        let l = self.min_length;
        let reach = |big_r: f64| big_r * (l / (2.0 * big_r)).cos();
        let (mut lo, mut hi) = ((l / std::f64::consts::PI).max(r), r + l);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if reach(mid) >= r {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        1.05 * hi
    }

    pub(crate) fn validate(&self) -> Result<(), crate::PlanError> {
        use crate::bounds::{MAX_LENGTH, MIN_LENGTH, MIN_TURN_RADIUS, SEGMENT_TIME};
        use crate::error::invalid;
        SEGMENT_TIME.check(self.segment_time)?;
        MIN_LENGTH.check(self.min_length)?;
        MAX_LENGTH.check(self.max_length)?;
        MIN_TURN_RADIUS.check(self.min_turn_radius)?;
        if self.min_length >= self.max_length {
            return Err(invalid(
                "limits.min_length",
                format!(
                    "must be less than limits.max_length ({} ≥ {})",
                    self.min_length, self.max_length
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bezier::{QuadBezier, Vec2};

    #[test]
    fn a_min_length_arc_of_the_loiter_circle_respects_the_turn_radius() {
        // The Bézier between tangents at the ends of an arc of ℓ_min on the
        // loiter circle: its exact peak curvature stays within 1/r_turn, and
        // a circle 10% tighter would not.
        let limits = Limits::default();
        let arc = |radius: f64| {
            let theta = limits.min_length / radius;
            let p0 = Vec2::new(radius, 0.0);
            let p2 = Vec2::new(radius * theta.cos(), radius * theta.sin());
            let p1 = Vec2::new(radius, radius * (theta / 2.0).tan());
            QuadBezier::new(p0, p1, p2)
        };
        let r = limits.loiter_radius();
        assert!(arc(r).max_curvature() * limits.min_turn_radius <= 1.0);
        assert!(arc(0.9 * r).max_curvature() * limits.min_turn_radius > 1.0);
    }
}
