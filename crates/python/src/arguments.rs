//! The plain arguments of the module's functions (a scenario's kind, seed,
//! objective and variant), checked as the documents are: a wrong type or
//! value raises `InvalidInputError` naming the argument, never a bare
//! `TypeError` or `OverflowError`.

use crate::errors;
use planner::error::invalid;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyString};

fn refused(value: &Bound<'_, PyAny>, field: &str, reason: &str) -> PyErr {
    errors::to_py(value.py(), invalid(field, reason))
}

/// A string argument.
pub fn text(field: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    value
        .cast::<PyString>()
        .map(|s| s.to_string())
        .map_err(|_| refused(value, field, "must be a string"))
}

/// A string argument; `default` when it is omitted or None.
pub fn text_or(field: &str, value: Option<&Bound<'_, PyAny>>, default: &str) -> PyResult<String> {
    value.map_or_else(|| Ok(default.into()), |v| text(field, v))
}

/// A seed: an integer (numpy's too, never a bool or a float) from 0 to
/// 2^64 − 1; `default` when it is omitted or None.
pub fn seed_or(value: Option<&Bound<'_, PyAny>>, default: u64) -> PyResult<u64> {
    let Some(value) = value else {
        return Ok(default);
    };
    let reason = "must be an integer from 0 to 2^64 - 1";
    if value.is_instance_of::<PyBool>() {
        return Err(refused(value, "seed", reason));
    }
    value
        .extract::<u64>()
        .map_err(|_| refused(value, "seed", reason))
}
