//! The interface every constraint kind of the window implements, and what
//! the kinds share: the problem with its chain map, the iterate a
//! linearisation is taken at, and the running violation they add into.
//!
//! Each kind lives in a file of its own (as each of Clarabel's cones does)
//! and is listed once in `KINDS` (`scp/mod.rs`). The SCP loop walks that
//! list in order, and the order is part of the behaviour: Clarabel's
//! result depends on the order of its rows and variables, and floating
//! point addition on the order of the terms, so the kinds emit rows, take
//! slacks and add violation in the order of the list.

use super::chain::{dot, Chain};
use super::subproblem::Subproblem;
use super::WindowProblem;
use crate::bezier::QuadBezier;
use crate::quadrature::Rule;

/// What every part of the SCP reads: the problem, the map from decision
/// vector to control points, and the quadrature rule of the models.
pub(super) struct Context<'p, 'a> {
    pub(super) problem: &'p WindowProblem<'a>,
    pub(super) chain: Chain,
    pub(super) rule: Rule,
}

impl<'p, 'a> Context<'p, 'a> {
    pub(super) fn new(problem: &'p WindowProblem<'a>) -> Self {
        Context {
            problem,
            chain: Chain::of(problem),
            rule: Rule::gauss_legendre(problem.settings.quadrature_nodes),
        }
    }

    /// The length model of a segment: the quadrature of |B'| plus the
    /// correction that makes it exact at the iterate.
    pub(super) fn model_length(&self, c: &QuadBezier, correction: f64) -> f64 {
        self.rule.integrate(|t| c.derivative(t).norm()) + correction
    }
}

/// The iterate a linearisation is taken at, with the length model that the
/// objective and the length bounds share.
pub(super) struct Iterate {
    pub(super) z: Vec<f64>,
    pub(super) curves: Vec<QuadBezier>,
    /// Exact length minus the model's quadrature, per segment.
    pub(super) length_correction: Vec<f64>,
}

impl Iterate {
    pub(super) fn new(cx: &Context, z: &[f64], curves: &[QuadBezier]) -> Self {
        Iterate {
            z: z.to_vec(),
            curves: curves.to_vec(),
            length_correction: curves
                .iter()
                .map(|c| c.arc_length() - cx.rule.integrate(|t| c.derivative(t).norm()))
                .collect(),
        }
    }
}

/// A trial point of the model merit: its curves and its step from the
/// iterate.
pub(super) struct Trial<'t> {
    pub(super) at: &'t Iterate,
    pub(super) curves: &'t [QuadBezier],
    /// z − z̄.
    pub(super) dz: Vec<f64>,
}

impl<'t> Trial<'t> {
    pub(super) fn new(at: &'t Iterate, z: &[f64], curves: &'t [QuadBezier]) -> Self {
        Trial {
            at,
            curves,
            dz: z.iter().zip(&at.z).map(|(a, b)| a - b).collect(),
        }
    }

    /// The first-order change, over this step, of a function with gradient
    /// `g` over z.
    pub(super) fn lin_at(&self, g: &[f64]) -> f64 {
        dot(g, &self.dz)
    }
}

/// The running violation the kinds add into, each in turn.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Tally {
    /// Constraint violation, priced by the penalty.
    pub(super) violation: f64,
    /// The soft preferences' own cost, in merit units.
    pub(super) soft: f64,
}

/// One kind of constraint of the window (or a soft preference), linearised
/// at an iterate. The hooks default to nothing: a kind implements the
/// per-segment ones, the per-window ones, or both.
pub(super) trait ConstraintKind {
    /// Linearises (and screens) the kind at `at` for a step that stays
    /// inside the trust region of radius `trust` (∞-norm on every control
    /// point that moves).
    fn linearize(cx: &Context, at: &Iterate, trust: f64) -> Self
    where
        Self: Sized;

    /// A soft preference is part of the objective: its rows follow the
    /// objective's and it adds to `Tally::soft`, not to the violation.
    fn is_soft(&self) -> bool {
        false
    }

    /// Adds segment i's linearised rows, with their slacks.
    fn segment_rows(&self, _cx: &Context, _at: &Iterate, _i: usize, _sub: &mut Subproblem) {}

    /// Adds the rows that belong to the window, not to one segment.
    fn window_rows(&self, _cx: &Context, _at: &Iterate, _sub: &mut Subproblem) {}

    /// Adds the model's violation of segment i at a trial point.
    fn segment_model_violation(
        &self,
        _cx: &Context,
        _trial: &Trial,
        _i: usize,
        _tally: &mut Tally,
    ) {
    }

    /// Adds the model's violation of the window rows at a trial point.
    fn window_model_violation(&self, _cx: &Context, _trial: &Trial, _tally: &mut Tally) {}

    /// Adds segment i's exact violation, as the true merit and the polish
    /// price it.
    fn segment_violation(
        &self,
        _cx: &Context,
        _at: &Iterate,
        _curves: &[QuadBezier],
        _i: usize,
        _tally: &mut Tally,
    ) {
    }

    /// Adds the window's exact violation (or a soft preference's cost).
    fn window_violation(
        &self,
        _cx: &Context,
        _at: &Iterate,
        _curves: &[QuadBezier],
        _tally: &mut Tally,
    ) {
    }
}

/// A kind's entry in `KINDS`: its linearisation, boxed.
pub(super) type Linearize = fn(&Context, &Iterate, f64) -> Box<dyn ConstraintKind>;

pub(super) fn linearized<K: ConstraintKind + 'static>(
    cx: &Context,
    at: &Iterate,
    trust: f64,
) -> Box<dyn ConstraintKind> {
    Box::new(K::linearize(cx, at, trust))
}
