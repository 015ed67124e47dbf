"""Value types and the three planning calls.

Everything here arranges arguments; nothing plans or converts. Inputs may
be these dataclasses, plain dicts in the scenario-document format, or numpy
arrays: the core reads them directly (no JSON), and the answers come back as
the core's result classes. The errors are the core's own classes, raised
from Rust.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavplan import _core
from uavplan._core import InvalidInputError, MissionResult, Planner, WindowResult

#: The planner handle of calls that name none: this process's guide cache.
_DEFAULT_PLANNER = Planner()


@dataclass(frozen=True)
class Limits:
    """Segment duration (s), arc-length bounds (m) and turn radius (m)."""

    segment_time: float = 1.0
    min_length: float = 10.0
    max_length: float = 15.0
    min_turn_radius: float = 5.0
    instantaneous_speed_limits: bool = True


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
    """A circle moving at constant velocity (m/s); ``center`` is at time 0. Its keep-out radius
    grows by ``radius_growth`` m/s from time 0 (the uncertainty of a prediction)."""

    center: tuple[float, float]
    radius: float
    velocity: tuple[float, float]
    radius_growth: float = 0.0


@dataclass(frozen=True)
class State:
    """Position (m), optional velocity (m/s; None = free heading), time (s)."""

    position: tuple[float, float]
    velocity: tuple[float, float] | None = None
    time: float = 0.0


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


def _segments(value: Iterable[Any] | np.ndarray) -> list[Any]:
    """Segment documents as they are, or control points (an (n, 3, 2) array) as documents."""
    return [s if isinstance(s, Mapping) else {"control_points": s} for s in value]


def defaults() -> dict[str, Any]:
    """The planner's defaults (limits, aircraft, window size): one source."""
    return _core.defaults()


def trap_scenarios(objective: str = "length") -> list[dict[str, Any]]:
    """The guidance study's traps as scenario documents: U-shaped walls of
    overlapping circles opening toward the start, in five sizes, a long wall
    with one gap near its end, in three widths, and a baffle (a gap the
    aircraft cannot use), all built by the core."""
    docs = _core.trap_scenarios()
    for d in docs:
        d["objective"] = objective
        if objective != "length":
            d["name"] = f"{d['name']}-{objective}"
    return docs


def plan_window(
    state: State | Mapping[str, Any],
    goal: Sequence[float] | np.ndarray | Mapping[str, float],
    static_obstacles: Iterable[Any] | np.ndarray | None = None,
    dynamic_obstacles: Iterable[Any] | np.ndarray | None = None,
    *,
    trajectory_obstacles: Iterable[Any] | None = None,
    no_fly_zones: Iterable[Any] | Mapping[str, Any] | None = None,
    origin: Sequence[float] | Mapping[str, float] | None = None,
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
    backup: bool | None = None,
    hold_horizon: float | None = None,
    solve_budget: int | None = None,
    warm_start: Iterable[Any] | np.ndarray | None = None,
    warm_start_backup: Iterable[Any] | np.ndarray | None = None,
    resume_rescue_after: int | None = None,
    time_budget_ms: float | None = None,
    planner: Planner | None = None,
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
    plan arrives) and are never flown. ``backup``: every receding plan ends
    in a verified way to hold (``result.backup``: it branches off after
    ``result.backup_follows`` segments and ends in a closed lap of
    ``result.backup_lap`` segments); ``False`` is the paper's method.
    ``hold_horizon``: how long (s) the backup must stay clear of the moving
    obstacles known. ``solve_budget``: the most convex subproblems the window
    solves when it has a ``warm_start_backup`` to fall back on; then it
    answers with the best plan found by then, or ``continue``. ``warm_start``: the previous answer's
    ``segments[1:backup_follows]`` (or ``control_points``); with
    ``warm_start_backup``, its ``backup.segments``, a window that finds no
    new plan answers ``status == "continue"`` with those two when they still
    verify from ``state``. ``None`` takes the planner's default.
    ``resume_rescue_after``: the previous answer's ``resume_rescue_after``; after a
    ``continue`` whose solve budget ran out, this window carries the rescue on where
    that one stopped instead of trying again the guesses that just failed; ``None``
    searches afresh.
    ``trajectory_obstacles``: other aircraft's predicted flights, each ``{"segments": [...],
    "lap": n, "radius": r, "radius_growth": g}`` (segment documents on the window's segment grid,
    the last ``lap`` a closed lap repeated), kept ``radius`` metres from at every instant.
    ``no_fly_zones``: convex polygons, each ``{"vertices": [[x, y], ...]}`` (either winding),
    never entered and kept ``safety_margin`` metres from, in continuous time.
    ``origin``: [lat, lon, alt] of the local frame; with it the state's position and the goal may
    be {lat, lon} and ``no_fly_zones`` GeoJSON (docs/guide.md#geographic-documents).
    ``planner``: the handle whose guide cache the window uses (a service
    owns one; default: this module's).
    """
    doc: dict[str, Any] = {
        "state": state,
        "goal": goal,
        "static_obstacles": _obstacles(static_obstacles, "static_obstacles"),
        "dynamic_obstacles": _obstacles(dynamic_obstacles, "dynamic_obstacles"),
        "trajectory_obstacles": list(trajectory_obstacles or []),
        "no_fly_zones": no_fly_zones if isinstance(no_fly_zones, Mapping) else list(no_fly_zones or []),
        "objective": objective,
        "safety_margin": safety_margin,
    }
    if origin is not None:
        doc["origin"] = origin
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
    if backup is not None:
        doc["backup"] = backup
    if hold_horizon is not None:
        doc["hold_horizon"] = hold_horizon
    if solve_budget is not None:
        doc["solve_budget"] = solve_budget
    if warm_start is not None:
        doc["warm_start"] = _segments(warm_start)
    if warm_start_backup is not None:
        doc["warm_start_backup"] = _segments(warm_start_backup)
    if resume_rescue_after is not None:
        doc["resume_rescue_after"] = resume_rescue_after
    if time_budget_ms is not None:
        doc["time_budget_ms"] = time_budget_ms
    local = _localised(doc)
    return (planner or _DEFAULT_PLANNER).plan_window(doc if local is None else local.scenario)


def _scenario(scenario: Mapping[str, Any]) -> Mapping[str, Any]:
    if not isinstance(scenario, Mapping):
        raise InvalidInputError("scenario", "must be a mapping in the scenario-document format")
    scenario = with_waypoint_docs(scenario)
    local = _localised(scenario)
    return scenario if local is None else local.scenario


def _localised(doc: Mapping[str, Any]) -> Any:
    """A geographic document (an origin, {lat, lon} positions, GeoJSON zones) made local, as a
    ``LocalScenario`` whose warnings have been given as Python warnings; ``None`` for a local one.
    ``uavplan.airspace.document.localise(doc).answer(result.to_dict())`` gives a mission's answer
    in both frames; fleet answers (dicts) come in both frames already."""
    if not isinstance(doc, Mapping) or not _looks_geographic(doc):
        return None
    from uavplan.airspace.document import localise

    local = localise(doc)
    for message in local.warnings:
        warnings.warn(message, stacklevel=4)
    return local


def _looks_geographic(doc: Mapping[str, Any]) -> bool:
    """Cheaply, without importing the airspace libraries: the document uses a geographic form."""
    return (
        any(k in doc for k in ("origin", "start_time", "altitude"))
        or isinstance(doc.get("no_fly_zones"), Mapping)
        or isinstance(doc.get("start"), Mapping)
        or isinstance(doc.get("goal"), Mapping)
        or _has_geo_waypoint(doc)
        or any(
            isinstance(o, Mapping) and isinstance(o.get("center"), Mapping)
            for kind in ("static_obstacles", "dynamic_obstacles")
            if isinstance(doc.get(kind), list)
            for o in doc[kind]
        )
        or _has_geo_point(doc.get("state"), "position")
        or (
            isinstance(doc.get("aircraft"), list)
            and any(
                isinstance(a, Mapping)
                and (
                    _has_geo_point(a, "start")
                    or _has_geo_point(a, "goal")
                    or _has_geo_point(a.get("state"), "position")
                    or _has_geo_waypoint(a)
                )
                for a in doc["aircraft"]
            )
        )
    )


def _has_geo_waypoint(holder: Mapping[str, Any]) -> bool:
    waypoints = holder.get("waypoints")
    return isinstance(waypoints, list) and any(_has_geo_point(w, "position") for w in waypoints)


def _has_geo_point(holder: Any, key: str) -> bool:
    return isinstance(holder, Mapping) and isinstance(holder.get(key), Mapping)


def with_waypoint_docs(doc: Mapping[str, Any]) -> Mapping[str, Any]:
    """``doc`` with its waypoints, and each fleet aircraft's, in the document's form."""
    out = dict(doc)
    if "waypoints" in out:
        out["waypoints"] = waypoint_docs(out["waypoints"])
    if isinstance(out.get("aircraft"), list):
        out["aircraft"] = [
            {**a, "waypoints": waypoint_docs(a["waypoints"])}
            if isinstance(a, Mapping) and "waypoints" in a
            else a
            for a in out["aircraft"]
        ]
    return out


def waypoint_docs(value: Any) -> Any:
    """Waypoints in the forms a user may write them, as the document's {``position``, ``radius``?}:
    a bare [x, y], or a flat {``lat``, ``lon``, ``alt``?, ``radius``?}. Anything else is passed on
    unchanged, for validation to refuse by name."""
    if not isinstance(value, list):
        return value
    out: list[Any] = []
    for w in value:
        if isinstance(w, list | tuple):
            out.append({"position": list(w)})
        elif isinstance(w, Mapping) and "position" not in w and "lat" in w and "lon" in w:
            position = {k: w[k] for k in ("lat", "lon", "alt") if k in w}
            out.append({"position": position, **{k: v for k, v in w.items() if k not in position}})
        else:
            out.append(w)
    return out


def plan_mission(
    scenario: Mapping[str, Any], *, time_budget_ms: float | None = None, planner: Planner | None = None
) -> MissionResult:
    """Fly the receding horizon from ``start`` to ``goal`` of a scenario document."""
    return (planner or _DEFAULT_PLANNER).plan_mission(_scenario(scenario), False, time_budget_ms)


def plan_full_knowledge(
    scenario: Mapping[str, Any], *, time_budget_ms: float | None = None, planner: Planner | None = None
) -> MissionResult:
    """Optimise the whole mission at once with every obstacle known."""
    return (planner or _DEFAULT_PLANNER).plan_mission(_scenario(scenario), True, time_budget_ms)


def plan_fleet_window(request: Mapping[str, Any], *, planner: Planner | None = None) -> dict[str, Any]:
    """Plan one window for every aircraft of a fleet, each kept ``separation`` metres from the
    others' plans and backups at every instant (the ``POST /fleet/plan`` document in and out).

    ``request["aircraft"]`` lists each aircraft's ``id``, ``state``, ``goal`` and optional
    ``priority`` (higher is planned first), ``altitude`` band [lower, upper] (pairs whose bands do
    not overlap are not deconflicted), ``objective`` and ``previous`` (its entry of the previous
    answer, as returned). The rest is a window request's shared fields; ``aircraft_model`` is what
    a single window calls ``aircraft``. Each aircraft's answer says whether it ``planned``,
    ``flew_on`` along its previous commitment, is ``waiting`` to depart, or has ``no_safe_plan``.
    Raises ``InvalidInputError`` naming the bad field.
    """
    request = with_waypoint_docs(request) if isinstance(request, Mapping) else request
    local = _localised(request)
    if local is None:
        return (planner or _DEFAULT_PLANNER).plan_fleet_window(request)
    return dict(local.answer((planner or _DEFAULT_PLANNER).plan_fleet_window(local.scenario)))


def plan_fleet_mission(
    mission: Mapping[str, Any], *, time_budget_ms: float | None = None, planner: Planner | None = None
) -> dict[str, Any]:
    """Fly a fleet mission: one fleet window per step until every aircraft has arrived or ended
    (the ``POST /fleet/missions`` document in and out). ``mission["aircraft"]`` lists each
    aircraft's ``id``, ``start``, ``goal`` and optional ``start_velocity``, ``priority``,
    ``altitude`` and ``objective``; the rest is a scenario document's shared fields plus
    ``separation`` (m, default 10). The answer gives each aircraft's ``status``, ``reason``,
    ``segments``, ``backup`` and ``metrics``, and the fleet's ``min_separation``, ``closest``
    pair and per-step statistics.
    """
    mission = with_waypoint_docs(mission) if isinstance(mission, Mapping) else mission
    local = _localised(mission)
    if local is None:
        return (planner or _DEFAULT_PLANNER).plan_fleet_mission(mission, time_budget_ms)
    return dict(
        local.answer((planner or _DEFAULT_PLANNER).plan_fleet_mission(local.scenario, time_budget_ms))
    )
