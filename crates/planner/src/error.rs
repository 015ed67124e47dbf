//! The planner's typed errors.

use thiserror::Error;

/// Why the planner returned no plan. Every entry point answers with one of
/// these rather than with a path that breaks a limit or touches an obstacle.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// The request itself is unusable; `field` names the offending input.
    #[error("invalid {field}: {reason}")]
    InvalidInput {
        /// Document path of the input, e.g. `limits.min_length` or
        /// `static_obstacles[2].radius`; `body` when the fault lies in no
        /// one field (malformed JSON, say).
        field: String,
        /// What is wrong with it, for a human.
        reason: String,
    },
    /// No plan satisfies every constraint; nothing unsafe is returned.
    #[error("no feasible plan: {reason}")]
    Infeasible {
        /// What was tried and what stood in the way, for a human.
        reason: String,
    },
    /// The caller's time budget ran out before any safe plan was found.
    #[error("deadline: {reason}")]
    Deadline {
        /// What the budget ran out on, for a human.
        reason: String,
    },
    /// The solver could not decide (numerical trouble).
    #[error("solver failure: {reason}")]
    Solver {
        /// What went wrong, for a human.
        reason: String,
    },
}

/// An `InvalidInput` error naming `field`.
pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> PlanError {
    PlanError::InvalidInput {
        field: field.into(),
        reason: reason.into(),
    }
}

/// A document path for an error message, built only when there is an
/// error: every window validates every obstacle and keep-out it is given,
/// and a fleet window is given every other aircraft's flight, so formatting
/// each one's path up front would cost more than the checks themselves.
pub(crate) trait FieldName {
    fn name(self) -> String;
}

impl FieldName for &str {
    fn name(self) -> String {
        self.to_string()
    }
}

impl<F: FnOnce() -> String> FieldName for F {
    fn name(self) -> String {
        self()
    }
}

pub(crate) fn require_finite(field: impl FieldName, value: f64) -> Result<(), PlanError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            field.name(),
            format!("must be a finite number, got {value}"),
        ))
    }
}

pub(crate) fn require_positive(field: &str, value: f64) -> Result<(), PlanError> {
    require_finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be > 0, got {value}")))
    }
}

pub(crate) fn require_finite_point(
    field: impl FieldName,
    p: &crate::Vec2,
) -> Result<(), PlanError> {
    if p.x.is_finite() && p.y.is_finite() {
        Ok(())
    } else {
        Err(invalid(field.name(), "coordinates must be finite numbers"))
    }
}
