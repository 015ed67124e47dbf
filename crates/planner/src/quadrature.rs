//! Gauss–Legendre rules on [0, 1].
//!
//! Nodes are computed once by Newton's method on the Legendre recurrence, so
//! any order is available without tables that could hide a typo.

use std::sync::OnceLock;

/// A quadrature rule on [0, 1]: `sum(w_k f(t_k))` approximates `∫₀¹ f`.
#[derive(Debug, Clone)]
pub struct Rule {
    /// Abscissae t_k, all inside (0, 1).
    pub nodes: Vec<f64>,
    /// Weight w_k of each node, in the order of `nodes`; they sum to 1.
    pub weights: Vec<f64>,
}

impl Rule {
    /// The n-point Gauss–Legendre rule mapped to [0, 1].
    pub fn gauss_legendre(n: usize) -> Rule {
        assert!(n >= 1, "a quadrature rule needs at least one node");
        let mut nodes = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        for i in 0..n {
            // Chebyshev-like first guess, then Newton on P_n.
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            dp = if d != 0.0 { d } else { dp };
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes.push(0.5 * (1.0 - x));
            weights.push(0.5 * w);
        }
        Rule { nodes, weights }
    }

    /// The same rule repeated on `panels` equal sub-intervals of [0, 1].
    pub fn composite(n: usize, panels: usize) -> Rule {
        let base = Rule::gauss_legendre(n);
        let h = 1.0 / panels as f64;
        let mut nodes = Vec::with_capacity(n * panels);
        let mut weights = Vec::with_capacity(n * panels);
        for p in 0..panels {
            for (t, w) in base.nodes.iter().zip(&base.weights) {
                nodes.push((p as f64 + t) * h);
                weights.push(w * h);
            }
        }
        Rule { nodes, weights }
    }

    /// `sum(w_k f(t_k))`, the rule's approximation of `∫₀¹ f`.
    pub fn integrate(&self, f: impl Fn(f64) -> f64) -> f64 {
        self.nodes
            .iter()
            .zip(&self.weights)
            .map(|(&t, &w)| w * f(t))
            .sum()
    }
}

fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// The rule used wherever a value must be exact to round-off: arc length,
/// energy and the final checks. Two panels of 16 nodes integrate the speed of
/// any segment that passes the turn-radius limit to about 1e-12 relative.
pub fn accurate() -> &'static Rule {
    static RULE: OnceLock<Rule> = OnceLock::new();
    RULE.get_or_init(|| Rule::composite(16, 2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_exactly_up_to_degree_2n_minus_1() {
        for n in 1..=8 {
            let rule = Rule::gauss_legendre(n);
            for deg in 0..(2 * n) {
                let got = rule.integrate(|t| t.powi(deg as i32));
                let want = 1.0 / (deg as f64 + 1.0);
                assert!(
                    (got - want).abs() < 1e-13,
                    "n={n} deg={deg}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn composite_rule_matches_a_smooth_integral() {
        let got = accurate().integrate(|t| (3.0 * t).sin());
        let want = (1.0 - 3f64.cos()) / 3.0;
        assert!((got - want).abs() < 1e-14);
    }
}
