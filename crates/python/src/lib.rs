//! The Python extension `uavplan._core`: typed requests in (Python values
//! deserialised straight into the core's documents, no JSON), typed results
//! and exceptions out, the GIL released while planning, and no panic ever
//! crossing into the interpreter.

mod arguments;
mod convert;
mod errors;
mod results;

use planner::api::{self, MissionMode, WindowRequestDoc};
use planner::fleet::doc as fleet;
use planner::guidance::GuideCache;
use planner::scenario::Scenario;
use planner::PlanError;
use pyo3::prelude::*;
use results::{MissionResult, PlannedPath, WindowResult};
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

/// The bound on a planner's cached guides when none is given, bytes (128 MiB).
const DEFAULT_GUIDE_CACHE_BYTES: usize = 128 * 1024 * 1024;

/// A planner handle: what the planner keeps between calls, owned by its
/// caller (a process, a service), never by the core. Today that is the
/// cache of shortest-path guides that windows build for themselves, since
/// fleet clients send the same map window after window.
#[pyclass(frozen, module = "uavplan._core")]
struct Planner {
    guides: GuideCache,
}

#[pymethods]
impl Planner {
    /// A planner keeping the ``guide_cache_maps`` most recent guides of maps
    /// with at most ``guide_cache_max_circles`` static circles, holding at
    /// most ``guide_cache_max_bytes`` of them in all (the oldest go first).
    #[new]
    #[pyo3(signature = (guide_cache_maps=16, guide_cache_max_circles=2000, guide_cache_max_bytes=DEFAULT_GUIDE_CACHE_BYTES))]
    fn new(
        guide_cache_maps: usize,
        guide_cache_max_circles: usize,
        guide_cache_max_bytes: usize,
    ) -> Self {
        Planner {
            guides: GuideCache::new(guide_cache_maps, guide_cache_max_circles)
                .with_max_bytes(guide_cache_max_bytes),
        }
    }

    /// Plans one window from a request in the `POST /plan` document's shape.
    fn plan_window(
        &self,
        py: Python<'_>,
        request: &Bound<'_, PyAny>,
    ) -> PyResult<Py<WindowResult>> {
        let doc: WindowRequestDoc = convert::document(request)?;
        let guides = &self.guides;
        let response = guarded(py, move || api::run_window(&doc, guides))?;
        WindowResult::into_py(py, response)
    }

    /// Plans a whole mission from a scenario document.
    #[pyo3(signature = (scenario, full_knowledge=false, time_budget_ms=None))]
    fn plan_mission(
        &self,
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        full_knowledge: bool,
        time_budget_ms: Option<f64>,
    ) -> PyResult<Py<MissionResult>> {
        let doc: Scenario = convert::document(scenario)?;
        let mode = if full_knowledge {
            MissionMode::FullKnowledge
        } else {
            MissionMode::RecedingHorizon
        };
        let response = guarded(py, move || api::run_mission(&doc, mode, time_budget_ms))?;
        MissionResult::into_py(py, response)
    }

    /// Plans one fleet window from a request in the ``POST /fleet/plan``
    /// document's shape; answers with that route's document, as a dict.
    fn plan_fleet_window<'py>(
        &self,
        py: Python<'py>,
        request: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tree = convert::tree(request)?;
        let guides = &self.guides;
        let answer = guarded(py, move || fleet::run_fleet_window(tree, guides))?;
        convert::to_python(py, &answer)
    }

    /// Flies a fleet mission from a document in the ``POST /fleet/missions``
    /// shape; answers with that route's document, as a dict.
    #[pyo3(signature = (mission, time_budget_ms=None))]
    fn plan_fleet_mission<'py>(
        &self,
        py: Python<'py>,
        mission: &Bound<'py, PyAny>,
        time_budget_ms: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tree = convert::tree(mission)?;
        let answer = guarded(py, move || fleet::run_fleet_mission(tree, time_budget_ms))?;
        convert::to_python(py, &answer)
    }

    /// How many guides the cache holds now (at most ``guide_cache_maps``).
    #[getter]
    fn guides_held(&self) -> usize {
        self.guides.len()
    }

    /// The memory the cached guides hold now, bytes (at most ``guide_cache_max_bytes``).
    #[getter]
    fn guide_bytes_held(&self) -> usize {
        self.guides.bytes_held()
    }

    /// The bound on the cached guides' memory, bytes.
    #[getter]
    fn guide_cache_max_bytes(&self) -> usize {
        self.guides.max_bytes()
    }

    fn __repr__(&self) -> String {
        format!(
            "Planner(guide_cache_maps={}, guide_cache_max_circles={}, guide_cache_max_bytes={}, guides_held={})",
            self.guides.capacity(),
            self.guides.max_circles(),
            self.guides.max_bytes(),
            self.guides.len()
        )
    }
}

/// The trap scenarios of the guidance study, as scenario documents.
#[pyfunction]
fn trap_scenarios(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_python(py, &Scenario::trap_set())
}

/// A generated scenario document: the paper's random field (``kind="paper"``)
/// or a dense field (``"dense"``) drawn from ``seed``, or the paper's Figure 9
/// or 10 (``"figure9"``, ``"figure10"``) with its ``variant``'s velocities
/// (``"paper"`` as printed, ``"code"`` as in the authors' code), minimising
/// ``objective``. Each argument is checked even where it does not apply; a
/// bad one raises ``InvalidInputError`` naming it.
#[pyfunction]
#[pyo3(
    signature = (kind, seed=None, objective=None, variant=None),
    text_signature = "(kind, seed=1, objective='length', variant='paper')"
)]
fn scenario<'py>(
    py: Python<'py>,
    kind: &Bound<'py, PyAny>,
    seed: Option<&Bound<'py, PyAny>>,
    objective: Option<&Bound<'py, PyAny>>,
    variant: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let kind = arguments::text("kind", kind)?;
    let seed = arguments::seed_or(seed, 1)?;
    let objective = arguments::text_or("objective", objective, "length")?;
    let variant = arguments::text_or("variant", variant, "paper")?;
    let doc = guarded(py, move || {
        Scenario::generated(&kind, seed, &variant, &objective)
    })?;
    convert::to_python(py, &doc)
}

/// The defaults (limits, aircraft, window), as a document.
#[pyfunction]
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_python(py, &api::defaults())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<PlannedPath>()?;
    m.add_class::<WindowResult>()?;
    m.add_class::<MissionResult>()?;
    m.add_class::<Planner>()?;
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    m.add_function(wrap_pyfunction!(trap_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
