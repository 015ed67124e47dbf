"""Value types, errors and the three planning calls.

Everything here converts; nothing plans. Inputs may be these dataclasses,
plain dicts in the scenario-document format, or numpy arrays; they become the
core's JSON documents, and the answers come back as result objects.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from uavplan import _core


class InvalidInputError(ValueError):
    """The input is unusable. ``field`` names it, ``reason`` says why."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"invalid {field}: {reason}")
        self.field = field
        self.reason = reason


class PlanningError(RuntimeError):
    """Planning ran but produced no safe plan."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class InfeasibleError(PlanningError):
    """No starting guess converged to a plan within every limit."""


class SolverError(PlanningError):
    """The solver could not decide (numerical trouble or time budget spent)."""


@dataclass(frozen=True)
class Limits:
    """Segment duration (s), arc-length bounds (m) and turn radius (m)."""

    segment_time: float = 1.0
    min_length: float = 10.0
    max_length: float = 15.0
    min_turn_radius: float = 5.0
    instantaneous_speed_limits: bool = False


@dataclass(frozen=True)
class Aircraft:
    """Drag-model constants: density kg/m³, parasite area m², weight N, span m."""

    air_density: float = 1.225
    parasite_area: float = 0.2
    weight: float = 10.0
    span: float = 0.2
    oswald_efficiency: float = 0.9


@dataclass(frozen=True)
class StaticObstacle:
    """A circle: centre (m) and radius (m)."""

    center: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class DynamicObstacle:
    """A circle moving at constant velocity (m/s); ``center`` is at time 0."""

    center: tuple[float, float]
    radius: float
    velocity: tuple[float, float]


@dataclass(frozen=True)
class State:
    """Position (m), optional velocity (m/s; None = free heading), time (s)."""

    position: tuple[float, float]
    velocity: tuple[float, float] | None = None
    time: float = 0.0


def _plain(value: Any) -> Any:
    """Dataclasses, numpy arrays and scalars to JSON-ready Python values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: _plain(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _json_default(value: Any) -> Any:
    """What ``json`` cannot encode itself: dataclasses, numpy arrays and scalars, other mappings.

    Lazily, during encoding: normalising a whole request up front with ``_plain`` cost
    about 0.35 ms per 50-obstacle window, half as much as planning it."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): v for k, v in value.items()}
    raise TypeError(f"values of type {type(value).__name__} are not accepted")


def _obstacles(value: Any, kind: str) -> list[Any]:
    """Obstacles as dicts; an (n, 3) static or (n, 5) dynamic array works too."""
    if value is None:
        return []
    if isinstance(value, np.ndarray):
        width = 3 if kind == "static_obstacles" else 5
        if value.ndim != 2 or value.shape[1] != width:
            raise InvalidInputError(kind, f"an array must have shape (n, {width})")
        rows = value.tolist()
        if width == 3:
            return [{"center": r[:2], "radius": r[2]} for r in rows]
        return [{"center": r[:2], "radius": r[2], "velocity": r[3:]} for r in rows]
    return list(value)


def _json(doc: Any) -> str:
    try:
        return json.dumps(doc, allow_nan=False, default=_json_default)
    except ValueError as e:
        raise InvalidInputError("body", "numbers must be finite (no NaN or infinity)") from e
    except TypeError as e:
        raise InvalidInputError("body", str(e)) from e


def _call(answer: str) -> Any:
    doc = json.loads(answer)
    if "ok" in doc:
        return doc["ok"]
    err = doc["error"]
    if err["kind"] == "invalid_input":
        raise InvalidInputError(err["field"], err["reason"])
    if err["kind"] == "infeasible":
        raise InfeasibleError(err["reason"])
    raise SolverError(err["reason"])


@lru_cache(maxsize=1)
def _defaults() -> dict[str, Any]:
    return _call(_core.defaults_json())


def defaults() -> dict[str, Any]:
    """The planner's defaults (limits, aircraft, window size): one source."""
    return json.loads(json.dumps(_defaults()))


def trap_scenarios(objective: str = "length") -> list[dict[str, Any]]:
    """The guidance study's traps as scenario documents: U-shaped walls of
    overlapping circles opening toward the start, in five sizes, a long wall
    with one gap near its end, in three widths, and a baffle (a gap the
    aircraft cannot use), all built by the core."""
    docs = _call(_core.trap_scenarios_json())
    for d in docs:
        d["objective"] = objective
        if objective != "length":
            d["name"] = f"{d['name']}-{objective}"
    return docs


def _control_points(segments: Sequence[Mapping[str, Any]]) -> np.ndarray:
    if not segments:
        return np.zeros((0, 3, 2))
    return np.asarray([s["control_points"] for s in segments], dtype=float)


class _Result:
    """Common accessors of a planning answer (a dict from the core)."""

    def __init__(self, doc: dict[str, Any]) -> None:
        self._doc = doc
        self.segments: list[dict[str, Any]] = doc["segments"]
        self.status: str = doc["status"]
        self.reached_goal: bool = doc["reached_goal"]
        #: Control points, shape (n, 3, 2), metres.
        self.control_points: np.ndarray = _control_points(self.segments)
        #: Segment start times, shape (n,), seconds.
        self.start_times: np.ndarray = np.asarray([s["start_time"] for s in self.segments], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The answer as the JSON-ready document the service returns."""
        return json.loads(json.dumps(self._doc))

    def sample_count(self, rate_hz: float) -> int:
        """How many rows :meth:`sample` returns at ``rate_hz`` (0 without segments)."""
        rate = _sample_rate(rate_hz)
        if not self.segments:
            return 0
        return sum(_sample_steps(seg, rate) for seg in self.segments) + 1

    def sample(self, rate_hz: float, max_samples: int | None = None) -> np.ndarray:
        """Time-parameterised samples: rows (t, x, y, vx, vy, heading_rad).

        Each segment is sampled at ``ceil(duration * rate_hz)`` evenly spaced
        times from its start, and the last segment's end is added. With
        ``max_samples``, more rows than that raise ``InvalidInputError``
        (field ``samples_hz``) before any is made.
        """
        rate = _sample_rate(rate_hz)
        if max_samples is not None:
            n = self.sample_count(rate)
            if n > max_samples:
                span = self.segments[-1]["end_time"] - self.segments[0]["start_time"]
                raise InvalidInputError(
                    "samples_hz", f"would give {n} samples over {span:.6g} s, more than {max_samples}"
                )
        rows = []
        for seg in self.segments:
            p = np.asarray(seg["control_points"], dtype=float)
            t0, t1 = seg["start_time"], seg["end_time"]
            n = _sample_steps(seg, rate)
            for k in range(n + (seg is self.segments[-1])):
                s = min(k / n, 1.0)
                pos = (1 - s) ** 2 * p[0] + 2 * (1 - s) * s * p[1] + s**2 * p[2]
                vel = (2 * (1 - s) * (p[1] - p[0]) + 2 * s * (p[2] - p[1])) / (t1 - t0)
                rows.append([t0 + s * (t1 - t0), *pos, *vel, math.atan2(vel[1], vel[0])])
        return np.asarray(rows, dtype=float).reshape(-1, 6)


def _sample_rate(rate_hz: Any) -> float:
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise InvalidInputError("samples_hz", "must be a positive finite number")
    return float(rate_hz)


def _sample_steps(seg: Mapping[str, Any], rate_hz: float) -> int:
    """Samples of one segment before its end point: ``ceil(duration * rate)``, at least 1."""
    return max(1, math.ceil((seg["end_time"] - seg["start_time"]) * rate_hz))


class WindowResult(_Result):
    """One window: ``segments`` (the first is flown, the rest look ahead)."""

    def __init__(self, doc: dict[str, Any]) -> None:
        super().__init__(doc)
        self.commit: int = doc["commit"]
        self.objective_value: float = doc["objective_value"]
        self.min_clearance: float = doc["min_clearance"]
        self.stats: dict[str, Any] = doc["stats"]
        self.starts: list[dict[str, Any]] = doc["starts"]

    def __repr__(self) -> str:
        return (
            f"WindowResult(status={self.status!r}, segments={len(self.segments)}, "
            f"reached_goal={self.reached_goal}, objective={self.objective_value:.4g})"
        )


class MissionResult(_Result):
    """A whole mission: committed ``segments``, per-window stats, metrics."""

    def __init__(self, doc: dict[str, Any]) -> None:
        super().__init__(doc)
        self.reason: str | None = doc["reason"]
        self.mode: str = doc["mode"]
        self.windows: list[dict[str, Any]] = doc["windows"]
        #: length (m), time (s), energy (J), min_clearance (m), segments.
        self.metrics: dict[str, Any] = doc["metrics"]

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"MissionResult(status={self.status!r}, segments={m['segments']}, "
            f"length={m['length']:.2f} m, time={m['time']:.1f} s, energy={m['energy']:.1f} J)"
        )


def plan_window(
    state: State | Mapping[str, Any],
    goal: Sequence[float] | np.ndarray,
    static_obstacles: Iterable[Any] | np.ndarray | None = None,
    dynamic_obstacles: Iterable[Any] | np.ndarray | None = None,
    *,
    objective: str = "length",
    limits: Limits | Mapping[str, Any] | None = None,
    segments: int | None = None,
    field_of_view: float | None = None,
    aircraft: Aircraft | Mapping[str, Any] | None = None,
    safety_margin: float = 0.0,
    start_policy: str | None = None,
    guidance: str | None = None,
    room_to_hold: bool | None = None,
    viability_tail: int | None = None,
    warm_start: Iterable[Any] | np.ndarray | None = None,
    time_budget_ms: float | None = None,
) -> WindowResult:
    """Plan one receding-horizon window from ``state`` toward ``goal``.

    Raises ``InvalidInputError`` (a ``ValueError``) naming the bad field, and
    ``InfeasibleError`` when no plan clears every obstacle in view within the
    limits. A returned plan has passed the planner's exact check.

    ``start_policy``: ``"paper"`` (all three starts, best kept) or
    ``"first_feasible"``. ``guidance``: ``"paper"`` (straight-line cost-to-go)
    or ``"shortest_path"`` (around every static obstacle given, which then
    acts as the remembered map; only those in the field of view constrain
    the window). ``room_to_hold``: prefer plans that end with a clear holding
    circle (arrives more often in clutter, costs time). ``viability_tail``:
    how many unscored segments (0 to ``defaults()["max_viability_tail"]``)
    the window must also find flyable after the planned ones, against the
    obstacles in view, so that it does not end where no next window can go
    on; they come back in ``to_dict()["tail"]`` (empty when it is 0 or the
    plan arrives) and are never flown. ``None`` takes the planner's default.
    """
    doc: dict[str, Any] = {
        "state": state,
        "goal": goal,
        "static_obstacles": _obstacles(static_obstacles, "static_obstacles"),
        "dynamic_obstacles": _obstacles(dynamic_obstacles, "dynamic_obstacles"),
        "objective": objective,
        "safety_margin": safety_margin,
    }
    if limits is not None:
        doc["limits"] = limits
    if segments is not None:
        doc["segments"] = segments
    if field_of_view is not None:
        doc["field_of_view"] = field_of_view
    if aircraft is not None:
        doc["aircraft"] = aircraft
    if start_policy is not None:
        doc["start_policy"] = start_policy
    if guidance is not None:
        doc["guidance"] = guidance
    if room_to_hold is not None:
        doc["room_to_hold"] = room_to_hold
    if viability_tail is not None:
        doc["viability_tail"] = viability_tail
    if warm_start is not None:
        ws = _plain(warm_start)
        doc["warm_start"] = [s if isinstance(s, dict) else {"control_points": s} for s in ws]
    if time_budget_ms is not None:
        doc["time_budget_ms"] = time_budget_ms
    return WindowResult(_call(_core.plan_window_json(_json(doc))))


def _scenario(scenario: Mapping[str, Any]) -> str:
    if not isinstance(scenario, Mapping):
        raise InvalidInputError("scenario", "must be a mapping in the scenario-document format")
    return _json(scenario)


def plan_mission(scenario: Mapping[str, Any], *, time_budget_ms: float | None = None) -> MissionResult:
    """Fly the receding horizon from ``start`` to ``goal`` of a scenario document."""
    return MissionResult(_call(_core.plan_mission_json(_scenario(scenario), False, time_budget_ms)))


def plan_full_knowledge(scenario: Mapping[str, Any], *, time_budget_ms: float | None = None) -> MissionResult:
    """Optimise the whole mission at once with every obstacle known."""
    return MissionResult(_call(_core.plan_mission_json(_scenario(scenario), True, time_budget_ms)))
