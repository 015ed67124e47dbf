//! The aircraft's drag and propulsive-efficiency model (paper sec. II.C.3).

use serde::{Deserialize, Serialize};

/// Carson-style drag D(V) = k_p V² + k_i / V² with
/// k_p = ρ f / (2W) and k_i = 2W / (ρ b² π e0), and the paper's piecewise
/// propulsive efficiency η(V). Defaults are the authors' public constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Aircraft {
    /// Air density ρ, kg/m³.
    pub air_density: f64,
    /// Parasite area f, m².
    pub parasite_area: f64,
    /// Weight W, N.
    pub weight: f64,
    /// Wing span b, m.
    pub span: f64,
    /// Oswald efficiency e0.
    pub oswald_efficiency: f64,
}

impl Default for Aircraft {
    fn default() -> Self {
        Aircraft {
            air_density: 1.225,
            parasite_area: 0.2,
            weight: 10.0,
            span: 0.2,
            oswald_efficiency: 0.9,
        }
    }
}

impl Aircraft {
    /// k_p = ρ f / (2W), the coefficient of V² in D(V).
    pub fn parasite_coefficient(&self) -> f64 {
        self.air_density * self.parasite_area / (2.0 * self.weight)
    }

    /// k_i = 2W / (ρ b² π e0), the coefficient of 1/V² in D(V).
    pub fn induced_coefficient(&self) -> f64 {
        2.0 * self.weight
            / (self.air_density
                * self.span
                * self.span
                * std::f64::consts::PI
                * self.oswald_efficiency)
    }

    /// Drag at airspeed V (m/s), N.
    pub fn drag(&self, speed: f64) -> f64 {
        let v2 = speed * speed;
        self.parasite_coefficient() * v2 + self.induced_coefficient() / v2
    }

    /// Airspeed where the paper's η(V) falls to zero, m/s.
    pub const EFFICIENCY_CUTOFF_SPEED: f64 = 20.0;

    /// The paper's propulsive efficiency η(V), dimensionless, at airspeed V
    /// (m/s). From `EFFICIENCY_CUTOFF_SPEED` up it is a tiny positive
    /// constant, so D/η stays finite but prohibitive there.
    pub fn efficiency(speed: f64) -> f64 {
        if speed <= 10.0 {
            0.06 * speed
        } else if speed < Self::EFFICIENCY_CUTOFF_SPEED {
            ((-0.0024 * speed + 0.084) * speed - 0.9) * speed + 3.6
        } else {
            0.00001
        }
    }

    /// Energy per metre flown at airspeed V: D/η, J/m.
    pub fn energy_per_metre(&self, speed: f64) -> f64 {
        let eta = Self::efficiency(speed).max(1e-9);
        self.drag(speed.max(1e-9)) / eta
    }

    /// The speed that minimises D/η and that minimum, (V_opt, (D/η)_opt).
    /// Golden-section search on a bracket refined from a coarse scan, since
    /// D/η is smooth and unimodal on (0, 20) for sane aircraft.
    pub fn optimal_cruise(&self) -> (f64, f64) {
        let f = |v: f64| self.energy_per_metre(v);
        let (mut best_v, mut best) = (1.0, f64::INFINITY);
        let mut v = 0.5;
        while v < 40.0 {
            let e = f(v);
            if e < best {
                best = e;
                best_v = v;
            }
            v += 0.05;
        }
        let (mut lo, mut hi) = ((best_v - 0.05).max(1e-3), best_v + 0.05);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..100 {
            let a = hi - g * (hi - lo);
            let b = lo + g * (hi - lo);
            if f(a) < f(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let v = 0.5 * (lo + hi);
        (v, f(v))
    }

    pub(crate) fn validate(&self) -> Result<(), crate::PlanError> {
        use crate::bounds::{AIR_DENSITY, OSWALD_EFFICIENCY, PARASITE_AREA, SPAN, WEIGHT};
        AIR_DENSITY.check(self.air_density)?;
        PARASITE_AREA.check(self.parasite_area)?;
        WEIGHT.check(self.weight)?;
        SPAN.check(self.span)?;
        OSWALD_EFFICIENCY.check(self.oswald_efficiency)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_coefficients_match_the_authors_constants() {
        let a = Aircraft::default();
        assert!((a.parasite_coefficient() - 0.01225).abs() < 1e-12);
        assert!((a.induced_coefficient() - 144.4).abs() < 0.05);
    }

    #[test]
    fn optimum_is_about_3_54_joules_per_metre_at_13_4_metres_per_second() {
        let (v, e) = Aircraft::default().optimal_cruise();
        assert!((v - 13.39).abs() < 0.01, "{v}");
        assert!((e - 3.540).abs() < 0.001, "{e}");
        for s in [10.0, 12.0, 13.0, 14.0, 15.0] {
            assert!(Aircraft::default().energy_per_metre(s) >= e);
        }
    }

    #[test]
    fn efficiency_is_continuous_at_its_breakpoint() {
        let below = Aircraft::efficiency(10.0);
        let above = Aircraft::efficiency(10.0 + 1e-9);
        assert!((below - above).abs() < 1e-6);
    }
}
