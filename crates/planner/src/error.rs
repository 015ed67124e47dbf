//! The planner's typed errors.

use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// The request itself is unusable; `field` names the offending input.
    #[error("invalid {field}: {reason}")]
    InvalidInput { field: String, reason: String },
    /// No plan satisfies every constraint; nothing unsafe is returned.
    #[error("no feasible plan: {reason}")]
    Infeasible { reason: String },
    /// The caller's time budget ran out before any safe plan was found.
    #[error("deadline: {reason}")]
    Deadline { reason: String },
    /// The solver could not decide (numerical trouble).
    #[error("solver failure: {reason}")]
    Solver { reason: String },
}

/// An `InvalidInput` error naming `field`.
pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> PlanError {
    PlanError::InvalidInput {
        field: field.into(),
        reason: reason.into(),
    }
}

pub(crate) fn require_finite(field: &str, value: f64) -> Result<(), PlanError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            field,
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

pub(crate) fn require_finite_point(field: &str, p: &crate::Vec2) -> Result<(), PlanError> {
    if p.x.is_finite() && p.y.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, "coordinates must be finite numbers"))
    }
}
