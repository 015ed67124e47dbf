//! The sparse constraint rows of a subproblem, in Clarabel's form.

use clarabel::solver::SupportedConeT;

/// Sparse rows for Clarabel's `A x + s = b, s ∈ K`.
#[derive(Default)]
pub(super) struct Rows {
    pub(super) i: Vec<usize>,
    pub(super) j: Vec<usize>,
    pub(super) v: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) cones: Vec<SupportedConeT<f64>>,
    pub(super) n: usize,
}

impl Rows {
    /// Appends one row of A (its nonzero coefficients) and its entry of b.
    fn push_row(&mut self, coeffs: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        for (j, v) in coeffs {
            if v != 0.0 {
                self.i.push(self.n);
                self.j.push(j);
                self.v.push(v);
            }
        }
        self.b.push(rhs);
        self.n += 1;
    }

    /// Σ coeffs·x ≤ rhs.
    pub(super) fn leq(&mut self, coeffs: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        self.push_row(coeffs, rhs);
        match self.cones.last_mut() {
            Some(SupportedConeT::NonnegativeConeT(k)) => *k += 1,
            _ => self.cones.push(SupportedConeT::NonnegativeConeT(1)),
        }
    }

    /// (b_0 − a_0·x, …, b_k − a_k·x) in the second-order cone.
    pub(super) fn soc(&mut self, rows: Vec<(Vec<(usize, f64)>, f64)>) {
        let dim = rows.len();
        for (coeffs, rhs) in rows {
            self.push_row(coeffs, rhs);
        }
        self.cones.push(SupportedConeT::SecondOrderConeT(dim));
    }
}
