//! The three objectives of paper eqs. 3–7, evaluated exactly, and the pieces
//! the convex model of each needs.

use crate::aircraft::Aircraft;
use crate::bezier::{QuadBezier, Vec2};
use crate::quadrature;
use serde::{Deserialize, Serialize};

/// What a plan minimises (paper eqs. 3–7); documents name it `length`,
/// `time` or `energy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// F = Σ ℓ_i + ℓ_f (eq. 3).
    #[default]
    Length,
    /// F = m Δt + ℓ_f / V_max (eq. 5).
    Time,
    /// F = Σ ∫ D/η dx + ℓ_f (D/η)_opt (eq. 7).
    Energy,
}

impl Objective {
    /// The objective a document names (`length`, `time`, `energy`); `None`
    /// for any other string.
    pub fn parse(name: &str) -> Option<Objective> {
        match name {
            "length" => Some(Objective::Length),
            "time" => Some(Objective::Time),
            "energy" => Some(Objective::Energy),
            _ => None,
        }
    }

    /// The document name, as `parse` accepts it.
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Length => "length",
            Objective::Time => "time",
            Objective::Energy => "energy",
        }
    }
}

/// Energy to fly one segment in `duration` seconds: ∫ (D/η)(V(t)) |B'(t)| dt
/// with the local speed V(t) = |B'(t)|/Δt, so a segment whose speed varies
/// pays for it.
pub fn segment_energy(aircraft: &Aircraft, curve: &QuadBezier, duration: f64) -> f64 {
    quadrature::accurate().integrate(|t| {
        let s = curve.derivative(t).norm();
        aircraft.energy_per_metre(s / duration) * s
    })
}

/// The energy model's integrand as a function of parametric speed s = |B'|:
/// h(s) = (D/η)(s/Δt) · s, with its first two derivatives by central
/// differences (η is only piecewise smooth, so analytic forms buy nothing).
pub fn energy_density_derivatives(aircraft: &Aircraft, s: f64, duration: f64) -> (f64, f64, f64) {
    let h = |x: f64| aircraft.energy_per_metre(x / duration) * x;
    let step = 1e-3 * s.max(1e-3);
    let f0 = h(s);
    let fp = h(s + step);
    let fm = h((s - step).max(1e-9));
    (
        f0,
        (fp - fm) / (2.0 * step),
        (fp - 2.0 * f0 + fm) / (step * step),
    )
}

/// What a window's objective needs beyond its segments.
#[derive(Debug, Clone, Copy)]
pub struct CostContext {
    /// Which objective the chain is scored by.
    pub objective: Objective,
    /// Drag and efficiency model; only the energy objective reads it.
    pub aircraft: Aircraft,
    /// (D/η)_opt, J/m.
    pub optimal_energy_per_metre: f64,
    /// V_max, m/s: turns the time objective's cost-to-go (m) into seconds.
    pub max_speed: f64,
    /// Δt, s: the time charged per segment, and the duration that sets each
    /// segment's speed for the energy objective.
    pub segment_time: f64,
}

impl CostContext {
    /// Exact objective of a chain of segments plus the straight-line
    /// cost-to-go from its end to `goal` (zero when it ends there).
    pub fn evaluate(&self, curves: &[QuadBezier], goal: Vec2) -> f64 {
        let end = curves.last().map(|c| c.p[2]).unwrap_or(goal);
        self.evaluate_with_to_go(curves, (goal - end).norm())
    }

    /// Exact objective of a chain plus a cost-to-go of `to_go` metres, scaled
    /// as the paper scales ℓ_f: by 1/V_max for time, (D/η)_opt for energy.
    pub fn evaluate_with_to_go(&self, curves: &[QuadBezier], to_go: f64) -> f64 {
        match self.objective {
            Objective::Length => curves.iter().map(|c| c.arc_length()).sum::<f64>() + to_go,
            Objective::Time => curves.len() as f64 * self.segment_time + to_go / self.max_speed,
            Objective::Energy => {
                curves
                    .iter()
                    .map(|c| segment_energy(&self.aircraft, c, self.segment_time))
                    .sum::<f64>()
                    + to_go * self.optimal_energy_per_metre
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(len: f64) -> QuadBezier {
        QuadBezier::new(
            Vec2::zeros(),
            Vec2::new(len / 2.0, 0.0),
            Vec2::new(len, 0.0),
        )
    }

    #[test]
    fn constant_speed_energy_is_drag_over_efficiency_times_length() {
        let a = Aircraft::default();
        for len in [10.0, 12.0, 15.0] {
            let got = segment_energy(&a, &straight(len), 1.0);
            let want = a.drag(len) / Aircraft::efficiency(len) * len;
            assert!((got - want).abs() < 1e-9 * want);
        }
    }

    #[test]
    fn varying_speed_costs_more_than_its_mean_speed() {
        let a = Aircraft::default();
        let uneven = QuadBezier::new(Vec2::zeros(), Vec2::new(4.0, 0.0), Vec2::new(13.0, 0.0));
        assert!(segment_energy(&a, &uneven, 1.0) > segment_energy(&a, &straight(13.0), 1.0));
    }

    #[test]
    fn table_1_minimum_length_row_within_three_percent() {
        // 14 straight segments of 10.1015 m at constant speed: the paper
        // reports 634.96 J for this path.
        let a = Aircraft::default();
        let seg = 141.4214 / 14.0;
        let e = 14.0 * segment_energy(&a, &straight(seg), 1.0);
        assert!((e - 634.96).abs() / 634.96 < 0.03, "{e}");
    }

    #[test]
    fn objectives_follow_the_paper_equations() {
        let ctx = CostContext {
            objective: Objective::Time,
            aircraft: Aircraft::default(),
            optimal_energy_per_metre: 3.54,
            max_speed: 15.0,
            segment_time: 1.0,
        };
        let c = [straight(12.0)];
        let goal = Vec2::new(42.0, 0.0);
        assert!((ctx.evaluate(&c, goal) - (1.0 + 30.0 / 15.0)).abs() < 1e-12);
        let len = CostContext {
            objective: Objective::Length,
            ..ctx
        };
        assert!((len.evaluate(&c, goal) - 42.0).abs() < 1e-9);
        let en = CostContext {
            objective: Objective::Energy,
            ..ctx
        };
        let want = segment_energy(&ctx.aircraft, &c[0], 1.0) + 30.0 * 3.54;
        assert!((en.evaluate(&c, goal) - want).abs() < 1e-9);
    }
}
