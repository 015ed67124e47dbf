//! The planning answers as Python classes: the answer document behind
//! typed getters, the control points and samples as numpy arrays, and the
//! sampling done here in Rust. An answer's `backup` (the verified way to
//! hold it ends in) is a `PlannedPath` of its own, with the same getters
//! and sampling as the path it follows.

use crate::convert::to_python;
use crate::errors;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use planner::api::{MissionResponseDoc, SegmentDoc, WindowResponseDoc};
use planner::error::invalid;
use planner::horizon::Segment;
use planner::sampling;
use pyo3::prelude::*;
use serde::Serialize;

/// The segments of an answer, with the accessors both results share.
struct Chain {
    segments: Vec<Segment>,
}

impl Chain {
    fn new(docs: &[SegmentDoc]) -> Self {
        Chain {
            segments: docs.iter().map(SegmentDoc::to_segment).collect(),
        }
    }

    fn control_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let rows: Vec<Vec<Vec<f64>>> = self
            .segments
            .iter()
            .map(|s| s.curve.p.iter().map(|p| vec![p.x, p.y]).collect())
            .collect();
        if rows.is_empty() {
            return PyArray3::zeros(py, [0, 3, 2], false);
        }
        PyArray3::from_vec3(py, &rows).expect("every segment has three 2-D points")
    }

    fn start_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let times: Vec<f64> = self.segments.iter().map(|s| s.start_time).collect();
        PyArray1::from_vec(py, times)
    }

    fn sample_count(&self, py: Python<'_>, rate_hz: f64) -> PyResult<usize> {
        let rate = sampling::validate_rate(rate_hz).map_err(|e| errors::to_py(py, e))?;
        Ok(sampling::sample_count(&self.segments, rate))
    }

    fn sample<'py>(
        &self,
        py: Python<'py>,
        rate_hz: f64,
        max_samples: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.sample_count(py, rate_hz)?;
        if let (Some(cap), Some(first), Some(last)) =
            (max_samples, self.segments.first(), self.segments.last())
        {
            if n > cap {
                let span = last.end_time() - first.start_time;
                let reason = format!("would give {n} samples over {span} s, more than {cap}");
                return Err(errors::to_py(py, invalid("samples_hz", reason)));
            }
        }
        let rows = sampling::sample(&self.segments, rate_hz);
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        PyArray1::from_vec(py, flat).reshape([rows.len(), 6])
    }
}

/// An enum's wire name (`"ok"`, `"reached_goal"`), for reprs.
fn wire_name<T: Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

/// A boolean as Python prints it.
fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}

/// One field of the answer document as plain Python values.
fn field<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, value)
}

/// What every answer is: a chain of segments, to read as numpy arrays or
/// sample, and whether it ends at the goal.
#[pyclass(subclass, frozen, module = "uavplan._core")]
pub struct PlannedPath {
    docs: Vec<SegmentDoc>,
    chain: Chain,
    reached_goal: bool,
}

impl PlannedPath {
    fn new(docs: &[SegmentDoc], reached_goal: bool) -> Self {
        PlannedPath {
            docs: docs.to_vec(),
            chain: Chain::new(docs),
            reached_goal,
        }
    }
}

#[pymethods]
impl PlannedPath {
    /// The path ends exactly at the goal.
    #[getter]
    fn reached_goal(&self) -> bool {
        self.reached_goal
    }
    /// The segments as documents (control points, times, length, speed).
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.docs)
    }
    /// Control points, shape (n, 3, 2), metres.
    #[getter]
    fn control_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        self.chain.control_points(py)
    }
    /// Segment start times, shape (n,), seconds.
    #[getter]
    fn start_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.chain.start_times(py)
    }
    /// How many rows :meth:`sample` returns at ``rate_hz`` (0 without segments).
    fn sample_count(&self, py: Python<'_>, rate_hz: f64) -> PyResult<usize> {
        self.chain.sample_count(py, rate_hz)
    }
    /// Rows (t, x, y, vx, vy, heading_rad): each segment at
    /// ``ceil(duration * rate_hz)`` evenly spaced times from its start, plus
    /// the last segment's end. More rows than ``max_samples`` raise
    /// ``InvalidInputError`` (field ``samples_hz``) before any is made.
    #[pyo3(signature = (rate_hz, max_samples=None))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        rate_hz: f64,
        max_samples: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.chain.sample(py, rate_hz, max_samples)
    }
    fn __repr__(&self) -> String {
        format!(
            "PlannedPath(segments={}, reached_goal={})",
            self.docs.len(),
            py_bool(self.reached_goal)
        )
    }
}

/// A backup as a path of its own: never at the goal (it holds instead).
fn backup_path(py: Python<'_>, docs: &[SegmentDoc]) -> PyResult<Py<PlannedPath>> {
    Py::new(py, PlannedPath::new(docs, false))
}

/// One window: ``segments`` (the first is flown, the rest look ahead) and
/// the ``backup`` they branch into.
#[pyclass(extends = PlannedPath, frozen, module = "uavplan._core")]
pub struct WindowResult {
    doc: WindowResponseDoc,
    backup: Py<PlannedPath>,
}

impl WindowResult {
    /// The answer as a Python object.
    pub fn into_py(py: Python<'_>, doc: WindowResponseDoc) -> PyResult<Py<WindowResult>> {
        let base = PlannedPath::new(&doc.segments, doc.reached_goal);
        let backup = backup_path(py, &doc.backup)?;
        Py::new(
            py,
            PyClassInitializer::from(base).add_subclass(WindowResult { doc, backup }),
        )
    }
}

#[pymethods]
impl WindowResult {
    /// ``"ok"``; ``"deadline"`` when the time budget cut the search short;
    /// ``"continue"`` when no new plan was found and the request's
    /// ``warm_start`` and ``warm_start_backup`` still verify: they are the
    /// answer's ``segments`` and ``backup``, to fly on.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.status)
    }
    /// The verified way to hold, as a path: it branches off after the
    /// first ``backup_follows`` segments and ends in ``backup_lap``
    /// segments of a closed holding pattern that repeats. Empty when the
    /// plan reaches the goal or backups are off. Send its ``segments``
    /// back as the next window's ``warm_start_backup``.
    #[getter]
    fn backup(&self, py: Python<'_>) -> Py<PlannedPath> {
        self.backup.clone_ref(py)
    }
    /// Segments of ``segments`` the backup follows (0 without one).
    #[getter]
    fn backup_follows(&self) -> usize {
        self.doc.backup_follows
    }
    /// Segments in the backup's closed lap (0 without one).
    #[getter]
    fn backup_lap(&self) -> usize {
        self.doc.backup_lap
    }
    /// On a ``"continue"`` answer whose solve budget ran out, where its
    /// rescue stopped: pass it as the next window's
    /// ``resume_rescue_after``. 0 on every other answer.
    #[getter]
    fn resume_rescue_after(&self) -> usize {
        self.doc.resume_rescue_after
    }
    /// Segments to fly before planning again.
    #[getter]
    fn commit(&self) -> usize {
        self.doc.commit
    }
    /// The plan's objective, in the objective's units.
    #[getter]
    fn objective_value(&self) -> f64 {
        self.doc.objective_value
    }
    /// Least exact clearance to the obstacles in view, m.
    #[getter]
    fn min_clearance(&self) -> f64 {
        self.doc.min_clearance
    }
    /// Work counters of the window.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.stats)
    }
    /// Every start solved, in order.
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.starts)
    }
    /// The answer as the document the service returns.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc)
    }
    fn __repr__(&self) -> String {
        format!(
            "WindowResult(status='{}', segments={}, backup={}, reached_goal={}, objective={:.4})",
            wire_name(&self.doc.status),
            self.doc.segments.len(),
            self.doc.backup.len(),
            py_bool(self.doc.reached_goal),
            self.doc.objective_value
        )
    }
}

/// A whole mission: flown ``segments``, the ``backup`` it is left on,
/// per-window stats, metrics.
#[pyclass(extends = PlannedPath, frozen, module = "uavplan._core")]
pub struct MissionResult {
    doc: MissionResponseDoc,
    backup: Py<PlannedPath>,
}

impl MissionResult {
    /// The answer as a Python object.
    pub fn into_py(py: Python<'_>, doc: MissionResponseDoc) -> PyResult<Py<MissionResult>> {
        let base = PlannedPath::new(&doc.segments, doc.reached_goal);
        let backup = backup_path(py, &doc.backup)?;
        Py::new(
            py,
            PyClassInitializer::from(base).add_subclass(MissionResult { doc, backup }),
        )
    }
}

#[pymethods]
impl MissionResult {
    /// How the mission ended: ``"reached_goal"``; ``"holding"`` (left on
    /// its verified backup, no way to the goal known: ``reason`` says
    /// why); ``"no_safe_plan"`` (a window found no plan and nothing safe
    /// was left to fly); ``"step_budget_exhausted"``; or ``"deadline"``.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.status)
    }
    /// What the aircraft is left committed to after ``segments``, as a
    /// path: the rest of its last plan and its backup, ending in
    /// ``backup_lap`` segments of a closed holding pattern that repeats.
    /// Empty when it arrived.
    #[getter]
    fn backup(&self, py: Python<'_>) -> Py<PlannedPath> {
        self.backup.clone_ref(py)
    }
    /// Segments in the closed lap that ends ``backup`` (0 without one).
    #[getter]
    fn backup_lap(&self) -> usize {
        self.doc.backup_lap
    }
    /// Why the mission ended short of the goal (``None`` when it arrived).
    #[getter]
    fn reason(&self) -> Option<String> {
        self.doc.reason.clone()
    }
    /// ``"receding_horizon"`` or ``"full_knowledge"``.
    #[getter]
    fn mode<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.mode)
    }
    /// Corridors the stuck detector gave up.
    #[getter]
    fn reroutes(&self) -> usize {
        self.doc.reroutes
    }
    /// One record per window.
    #[getter]
    fn windows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.windows)
    }
    /// length (m), time (s), energy (J), min_clearance (m), segments.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc.metrics)
    }
    /// The answer as the document the service returns.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.doc)
    }
    fn __repr__(&self) -> String {
        let m = &self.doc.metrics;
        format!(
            "MissionResult(status='{}', segments={}, length={:.2} m, time={:.1} s, energy={:.1} J)",
            wire_name(&self.doc.status),
            m.segments,
            m.length,
            m.time,
            m.energy
        )
    }
}
