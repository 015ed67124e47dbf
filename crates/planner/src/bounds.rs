//! The bounds of every planner setting, in one table that both the core's
//! validation and every outer layer read: `uavplan.defaults()["bounds"]`
//! exports it, and the service's request models are tested against it
//! field by field, so a bound cannot drift between layers.

use crate::error::{invalid, require_finite};
use crate::PlanError;
use serde::Serialize;

/// The admissible range of one numeric setting, named by its document path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bound {
    /// The setting's path in the scenario document (`limits.min_length`).
    pub field: &'static str,
    /// The least admissible value, if any.
    pub min: Option<f64>,
    /// Whether `min` itself is excluded (a strictly positive quantity).
    pub min_exclusive: bool,
    /// The greatest admissible value, if any (always included).
    pub max: Option<f64>,
}

impl Bound {
    const fn positive(field: &'static str) -> Self {
        Bound {
            field,
            min: Some(0.0),
            min_exclusive: true,
            max: None,
        }
    }

    const fn non_negative(field: &'static str) -> Self {
        Bound {
            field,
            min: Some(0.0),
            min_exclusive: false,
            max: None,
        }
    }

    const fn count(field: &'static str, min: usize, max: usize) -> Self {
        Bound {
            field,
            min: Some(min as f64),
            min_exclusive: false,
            max: Some(max as f64),
        }
    }

    const fn with_max(self, max: f64) -> Self {
        Bound {
            max: Some(max),
            ..self
        }
    }

    /// `value` if it is finite and within the bound, else an error naming
    /// the field.
    pub fn check(&self, value: f64) -> Result<f64, PlanError> {
        require_finite(self.field, value)?;
        if let Some(min) = self.min {
            if value < min || (self.min_exclusive && value == min) {
                let op = if self.min_exclusive { ">" } else { "≥" };
                return Err(invalid(
                    self.field,
                    format!("must be {op} {min}, got {value}"),
                ));
            }
        }
        if let Some(max) = self.max {
            if value > max {
                return Err(invalid(self.field, format!("must be ≤ {max}, got {value}")));
            }
        }
        Ok(value)
    }

    /// The same for a count.
    pub fn check_count(&self, value: usize) -> Result<usize, PlanError> {
        self.check(value as f64).map(|_| value)
    }
}

/// Δt, s.
pub const SEGMENT_TIME: Bound = Bound::positive("limits.segment_time");
/// ℓ_min, m (also below ℓ_max, checked with both).
pub const MIN_LENGTH: Bound = Bound::positive("limits.min_length");
/// ℓ_max, m.
pub const MAX_LENGTH: Bound = Bound::positive("limits.max_length");
/// r_turn, m; zero turns the limit off.
pub const MIN_TURN_RADIUS: Bound = Bound::non_negative("limits.min_turn_radius");
/// Air density, kg/m³.
pub const AIR_DENSITY: Bound = Bound::positive("aircraft.air_density");
/// Parasite (flat-plate) area, m².
pub const PARASITE_AREA: Bound = Bound::positive("aircraft.parasite_area");
/// Weight, N.
pub const WEIGHT: Bound = Bound::positive("aircraft.weight");
/// Wing span, m.
pub const SPAN: Bound = Bound::positive("aircraft.span");
/// Oswald efficiency: a fraction of the ideal elliptic lift distribution.
pub const OSWALD_EFFICIENCY: Bound = Bound::positive("aircraft.oswald_efficiency").with_max(1.0);
/// m, segments planned per window: at least the one flown, and few enough
/// that a window stays a small convex program.
pub const SEGMENTS_PER_WINDOW: Bound = Bound::count("segments_per_window", 1, 8);
/// Unscored segments checked flyable beyond the window.
pub const VIABILITY_TAIL: Bound = Bound::count("viability_tail", 0, 3);
/// How far the aircraft sees, m.
pub const FIELD_OF_VIEW: Bound = Bound::positive("field_of_view");
/// Added to every obstacle radius, m.
pub const SAFETY_MARGIN: Bound = Bound::non_negative("safety_margin");
/// How long a backup must stay clear of the known moving obstacles, s;
/// bounded because every lap in it is checked.
pub const HOLD_HORIZON: Bound = Bound::positive("hold_horizon").with_max(120.0);
/// Convex subproblems one window may solve: at least one, and few enough
/// that a window's work stays bounded whatever the caller asks.
pub const SOLVE_BUDGET: Bound = Bound::count("solve_budget", 1, 10_000);
/// Where a window carries on the rescue of the one before (a window
/// request's alone): the cycle of guesses wraps round, so any count is
/// meaningful; the cap keeps the cursor's sums far from overflow.
pub const RESUME_RESCUE_AFTER: Bound = Bound::count("resume_rescue_after", 0, 1_000_000);

/// Every bound, as `defaults()` reports them.
pub const ALL: [Bound; 16] = [
    SEGMENT_TIME,
    MIN_LENGTH,
    MAX_LENGTH,
    MIN_TURN_RADIUS,
    AIR_DENSITY,
    PARASITE_AREA,
    WEIGHT,
    SPAN,
    OSWALD_EFFICIENCY,
    SEGMENTS_PER_WINDOW,
    VIABILITY_TAIL,
    FIELD_OF_VIEW,
    SAFETY_MARGIN,
    HOLD_HORIZON,
    SOLVE_BUDGET,
    RESUME_RESCUE_AFTER,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_admit_their_range_and_name_the_field_outside_it() {
        assert_eq!(SEGMENT_TIME.check(0.5), Ok(0.5));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = SEGMENT_TIME.check(bad).unwrap_err();
            assert!(
                matches!(&err, PlanError::InvalidInput { field, .. } if field == "limits.segment_time")
            );
        }
        assert_eq!(MIN_TURN_RADIUS.check(0.0), Ok(0.0));
        assert!(MIN_TURN_RADIUS.check(-1e-9).is_err());
        assert_eq!(OSWALD_EFFICIENCY.check(1.0), Ok(1.0));
        assert!(OSWALD_EFFICIENCY.check(1.0 + 1e-9).is_err());
        assert_eq!(SEGMENTS_PER_WINDOW.check_count(8), Ok(8));
        assert!(SEGMENTS_PER_WINDOW.check_count(0).is_err());
        assert!(SEGMENTS_PER_WINDOW.check_count(9).is_err());
        assert!(VIABILITY_TAIL.check_count(4).is_err());
    }
}
