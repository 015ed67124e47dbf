//! The Python extension `uavplan._core`: JSON documents in and out (the
//! shapes of `crate::api`), the GIL released while planning, and no panic
//! ever crossing into the interpreter.

use crate::api;
use crate::scenario::Scenario;
use crate::PlanError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f` without the GIL; a panic becomes a solver error document.
fn guarded(
    py: Python<'_>,
    f: impl FnOnce() -> Result<serde_json::Value, PlanError> + Send,
) -> String {
    let out = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    let value = match out {
        Ok(Ok(v)) => serde_json::json!({ "ok": v }),
        Ok(Err(e)) => serde_json::json!({ "error": api::error_doc(&e) }),
        Err(_) => serde_json::json!({ "error": api::error_doc(&PlanError::Solver {
            reason: "internal error in the planner (a bug: please report the request)".into()
        }) }),
    };
    value.to_string()
}

fn to_value<T: serde::Serialize>(t: T) -> Result<serde_json::Value, PlanError> {
    serde_json::to_value(t).map_err(|e| PlanError::Solver {
        reason: e.to_string(),
    })
}

/// Plans one window from a JSON request document.
#[pyfunction]
fn plan_window_json(py: Python<'_>, request: String) -> String {
    guarded(py, move || {
        let doc: api::WindowRequestDoc = api::parse(&request)?;
        to_value(api::run_window(&doc)?)
    })
}

/// Plans a whole mission from a JSON scenario document.
#[pyfunction]
#[pyo3(signature = (scenario, full_knowledge=false, time_budget_ms=None))]
fn plan_mission_json(
    py: Python<'_>,
    scenario: String,
    full_knowledge: bool,
    time_budget_ms: Option<f64>,
) -> String {
    guarded(py, move || {
        let doc: Scenario = api::parse(&scenario)?;
        to_value(api::run_mission(&doc, full_knowledge, time_budget_ms)?)
    })
}

/// The trap scenarios of the guidance study (U-traps, walls with a gap), as
/// a JSON list of scenario documents.
#[pyfunction]
fn trap_scenarios_json(py: Python<'_>) -> String {
    guarded(py, || to_value(Scenario::trap_set()))
}

/// The defaults (limits, aircraft, window) as a JSON document.
#[pyfunction]
fn defaults_json(py: Python<'_>) -> String {
    guarded(py, || to_value(api::defaults()))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan_window_json, m)?)?;
    m.add_function(wrap_pyfunction!(plan_mission_json, m)?)?;
    m.add_function(wrap_pyfunction!(defaults_json, m)?)?;
    m.add_function(wrap_pyfunction!(trap_scenarios_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
