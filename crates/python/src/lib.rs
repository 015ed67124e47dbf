//! The Python extension `uavplan._core`: typed requests in (Python values
//! deserialised straight into the core's documents, no JSON), typed results
//! and exceptions out, the GIL released while planning, and no panic ever
//! crossing into the interpreter.

mod convert;
mod errors;
mod results;

use planner::api::{self, MissionMode, WindowRequestDoc};
use planner::scenario::Scenario;
use planner::PlanError;
use pyo3::prelude::*;
use results::{MissionResult, WindowResult};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f` without the GIL; a panic becomes a `SolverError`.
fn guarded<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, PlanError> + Send,
) -> PyResult<T> {
    let out = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    let result = out.unwrap_or_else(|_| {
        Err(PlanError::Solver {
            reason: "internal error in the planner (a bug: please report the request)".into(),
        })
    });
    result.map_err(|e| errors::to_py(py, e))
}

/// Plans one window from a request in the `POST /plan` document's shape.
#[pyfunction]
fn plan_window(py: Python<'_>, request: &Bound<'_, PyAny>) -> PyResult<WindowResult> {
    let doc: WindowRequestDoc = convert::document(request)?;
    let response = guarded(py, move || api::run_window(&doc))?;
    Ok(WindowResult::new(response))
}

/// Plans a whole mission from a scenario document.
#[pyfunction]
#[pyo3(signature = (scenario, full_knowledge=false, time_budget_ms=None))]
fn plan_mission(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    full_knowledge: bool,
    time_budget_ms: Option<f64>,
) -> PyResult<MissionResult> {
    let doc: Scenario = convert::document(scenario)?;
    let mode = if full_knowledge {
        MissionMode::FullKnowledge
    } else {
        MissionMode::RecedingHorizon
    };
    let response = guarded(py, move || api::run_mission(&doc, mode, time_budget_ms))?;
    Ok(MissionResult::new(response))
}

/// The trap scenarios of the guidance study, as scenario documents.
#[pyfunction]
fn trap_scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_python(py, &Scenario::trap_set())
}

/// The defaults (limits, aircraft, window), as a document.
#[pyfunction]
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_python(py, &api::defaults())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<WindowResult>()?;
    m.add_class::<MissionResult>()?;
    m.add_function(wrap_pyfunction!(plan_window, m)?)?;
    m.add_function(wrap_pyfunction!(plan_mission, m)?)?;
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    m.add_function(wrap_pyfunction!(trap_scenarios, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
