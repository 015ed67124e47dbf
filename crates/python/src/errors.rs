//! The exceptions the module raises, defined here so that Python code
//! catches them by class, never by matching a message:
//!
//! - `InvalidInputError(ValueError)`: the request is unusable; `.field`
//!   names the input, `.reason` says why.
//! - `PlanningError(RuntimeError)`: planning ran but gave no safe plan, with
//!   `.reason`; its subclasses `InfeasibleError` (no plan within every
//!   limit), `DeadlineError` (the time budget ran out first) and
//!   `SolverError` (numerical trouble, or a bug caught before it could
//!   cross into the interpreter).

use planner::PlanError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// The input is unusable: ``field`` names it, ``reason`` says why.
#[pyclass(extends = PyValueError, subclass, module = "uavplan._core")]
pub struct InvalidInputError {
    #[pyo3(get)]
    field: String,
    #[pyo3(get)]
    reason: String,
}

#[pymethods]
impl InvalidInputError {
    #[new]
    fn new(field: String, reason: String) -> Self {
        InvalidInputError { field, reason }
    }

    fn __str__(&self) -> String {
        format!("invalid {}: {}", self.field, self.reason)
    }
}

/// Planning ran but produced no safe plan; ``reason`` says why.
#[pyclass(extends = PyRuntimeError, subclass, module = "uavplan._core")]
pub struct PlanningError {
    #[pyo3(get)]
    reason: String,
}

#[pymethods]
impl PlanningError {
    #[new]
    fn new(reason: String) -> Self {
        PlanningError { reason }
    }

    fn __str__(&self) -> String {
        self.reason.clone()
    }
}

/// No starting guess converged to a plan within every limit.
#[pyclass(extends = PlanningError, module = "uavplan._core")]
pub struct InfeasibleError;

#[pymethods]
impl InfeasibleError {
    #[new]
    fn new(reason: String) -> PyClassInitializer<Self> {
        PyClassInitializer::from(PlanningError { reason }).add_subclass(InfeasibleError)
    }
}

/// The time budget ran out before any safe plan was found.
#[pyclass(extends = PlanningError, module = "uavplan._core")]
pub struct DeadlineError;

#[pymethods]
impl DeadlineError {
    #[new]
    fn new(reason: String) -> PyClassInitializer<Self> {
        PyClassInitializer::from(PlanningError { reason }).add_subclass(DeadlineError)
    }
}

/// The solver could not decide (numerical trouble).
#[pyclass(extends = PlanningError, module = "uavplan._core")]
pub struct SolverError;

#[pymethods]
impl SolverError {
    #[new]
    fn new(reason: String) -> PyClassInitializer<Self> {
        PyClassInitializer::from(PlanningError { reason }).add_subclass(SolverError)
    }
}

/// The Python exception for a core error.
pub fn to_py(py: Python<'_>, error: PlanError) -> PyErr {
    let made = match error {
        PlanError::InvalidInput { field, reason } => {
            Bound::new(py, InvalidInputError { field, reason }).map(Bound::into_any)
        }
        PlanError::Infeasible { reason } => {
            Bound::new(py, InfeasibleError::new(reason)).map(Bound::into_any)
        }
        PlanError::Deadline { reason } => {
            Bound::new(py, DeadlineError::new(reason)).map(Bound::into_any)
        }
        PlanError::Solver { reason } => {
            Bound::new(py, SolverError::new(reason)).map(Bound::into_any)
        }
    };
    match made {
        Ok(exception) => PyErr::from_value(exception),
        Err(e) => e,
    }
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<InvalidInputError>()?;
    m.add_class::<PlanningError>()?;
    m.add_class::<InfeasibleError>()?;
    m.add_class::<DeadlineError>()?;
    m.add_class::<SolverError>()?;
    Ok(())
}
