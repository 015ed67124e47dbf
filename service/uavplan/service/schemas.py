"""Pydantic v2 models of the HTTP documents.

The request models mirror the Rust core's JSON documents (``WindowRequestDoc``
and ``Scenario`` in ``crates/planner/src``) and validate them before the core
sees them, so a bad request gets a 422 naming the field. Every default comes
from :func:`uavplan.defaults` (the core's own defaults): nothing is re-typed
here. Numbers must be finite (no NaN, no infinity); coordinates and lengths
are bounded by :data:`COORD_BOUND`; unknown fields are rejected.

The response models only document the answers (OpenAPI); the service passes
the core's documents through unchanged, so they allow extra fields.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal, Self

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ModelWrapValidatorHandler,
    PrivateAttr,
    StrictBool,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from uavplan import defaults as _core_defaults
from uavplan import scenarios as _scenarios

DEFAULTS: dict[str, Any] = _core_defaults()
_LIM: dict[str, Any] = DEFAULTS["limits"]
_AIR: dict[str, Any] = DEFAULTS["aircraft"]

#: Largest absolute coordinate, length or time accepted (metres / seconds).
COORD_BOUND = 1e6
#: Shortest segment duration, s: mission times up to COORD_BOUND must still tell
#: a segment's start from its end in double precision.
MIN_SEGMENT_TIME = 1e-3
#: Hard per-list cap; the configurable total cap is ``Settings.max_obstacles``.
HARD_MAX_OBSTACLES = 100_000
#: Corners of one no-fly zone.
MAX_ZONE_VERTICES = 1_000
#: Most waypoints a mission may list.
MAX_WAYPOINTS = 1_000
#: A ``/plan`` goal this close to ``state.position`` is the start itself (422 naming ``goal``), m.
GOAL_AT_START_M = 1e-6
#: Most samples a ``samples_hz`` request may produce.
MAX_SAMPLES = 100_000
MAX_SEGMENTS: int = int(DEFAULTS["max_segments_per_window"])
MAX_VIABILITY_TAIL: int = int(DEFAULTS["max_viability_tail"])
_BOUNDS: dict[str, Any] = {b["field"]: b for b in DEFAULTS["bounds"]}
#: Longest ``hold_horizon`` accepted, s (the core's bound: every lap in it is checked).
MAX_HOLD_HORIZON: float = float(_BOUNDS["hold_horizon"]["max"])
#: Largest ``solve_budget`` accepted (the core's bound).
MAX_SOLVE_BUDGET: int = int(_BOUNDS["solve_budget"]["max"])
#: Largest ``resume_rescue_after`` accepted (the core's bound).
MAX_RESUME_RESCUE_AFTER: int = int(_BOUNDS["resume_rescue_after"]["max"])
#: Most segments a ``warm_start_backup`` may hold: a backup is a transition and laps covering
#: ``hold_horizon``, so its length grows as ``segment_time`` shrinks; the body cap bounds it too.
MAX_BACKUP_SEGMENTS = HARD_MAX_OBSTACLES

Objective = Literal["length", "time", "energy"]
StartPolicy = Literal["paper", "first_feasible"]
GuidanceMode = Literal["paper", "shortest_path"]
#: What ``GET /scenarios/{kind}`` generates (the core's ``GENERATED_KINDS``), and the figures' velocities.
ScenarioKind = Literal["paper", "dense", "figure9", "figure10"]
FigureVariant = Literal["paper", "code"]
#: Seeds of the generated fields are 64-bit unsigned integers.
MAX_SEED = 2**64 - 1


# Each number type is a JSON number (ints too, never strings or booleans), finite, within its bounds.
# They are spelt out (not built by a helper) so that a type checker sees them as type aliases.
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Coord = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-COORD_BOUND, le=COORD_BOUND)]
Point = Annotated[tuple[Coord, Coord], Field(description="[x, y], metres")]
Velocity = Annotated[tuple[Coord, Coord], Field(description="[vx, vy], m/s")]
PositiveLength = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=COORD_BOUND)]
NonNegLength = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=COORD_BOUND)]
Time = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-COORD_BOUND, le=COORD_BOUND)]
SegmentTime = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=MIN_SEGMENT_TIME, le=COORD_BOUND)]
Fraction = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)]
HoldHorizon = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=MAX_HOLD_HORIZON)]


def _whole_number(v: Any) -> Any:
    """A JSON number with no fractional part as an int: JSON Schema's ``integer`` (which the
    OpenAPI document states) accepts ``3.0``, so the service does too. Anything else is left for
    the strict check to refuse (``3.5``, ``"3"``, ``true``)."""
    if isinstance(v, float) and v.is_integer() and abs(v) <= 2**53:
        return int(v)
    return v


Count = Annotated[int, Field(strict=True), BeforeValidator(_whole_number)]
SolveBudget = Annotated[Count, Field(ge=1, le=MAX_SOLVE_BUDGET)]


def _nonzero(v: tuple[float, float] | None) -> tuple[float, float] | None:
    if v is not None and math.hypot(*v) < 1e-9:
        raise ValueError(
            "must be non-zero (a fixed-wing aircraft cannot hover); omit it to leave the heading free"
        )
    return v


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class StaticObstacle(Strict):
    center: Point
    radius: PositiveLength


class DynamicObstacle(Strict):
    center: Point = Field(description="centre at mission time 0, metres")
    radius: PositiveLength
    velocity: Velocity
    radius_growth: NonNegLength = Field(
        default=0.0,
        description="m/s: the keep-out radius at mission time t is radius + radius_growth * t "
        "(the uncertainty of a prediction), planned around exactly",
    )


class NoFlyZone(Strict):
    vertices: list[Point] = Field(
        min_length=3,
        max_length=MAX_ZONE_VERTICES,
        description="corners [x, y] of a convex polygon, metres, in order (either winding), "
        "none repeated or collinear; never entered and kept safety_margin from",
    )


class Waypoint(Strict):
    position: Point = Field(description="[x, y], metres: a via point passed before the goal")
    radius: PositiveLength = Field(
        default=DEFAULTS["waypoint_radius"],
        description="acceptance radius, m: passed when the flown path comes this close",
    )


class Limits(Strict):
    segment_time: SegmentTime = Field(default=_LIM["segment_time"], description="s per segment")
    min_length: PositiveLength = Field(default=_LIM["min_length"], description="m per segment")
    max_length: PositiveLength = Field(
        default=_LIM["max_length"], description="m per segment; > min_length", validate_default=True
    )
    min_turn_radius: NonNegLength = Field(default=_LIM["min_turn_radius"], description="m")
    instantaneous_speed_limits: Annotated[bool, Field(strict=True)] = _LIM["instantaneous_speed_limits"]

    @field_validator("max_length")
    @classmethod
    def _lengths_ordered(cls, v: float, info: ValidationInfo) -> float:
        lo = info.data.get("min_length")
        if lo is not None and not lo < v:
            raise ValueError(f"must be greater than min_length ({v} <= {lo})")
        return v


class Aircraft(Strict):
    air_density: PositiveLength = Field(default=_AIR["air_density"], description="kg/m^3")
    parasite_area: PositiveLength = Field(default=_AIR["parasite_area"], description="m^2")
    weight: PositiveLength = Field(default=_AIR["weight"], description="N")
    span: PositiveLength = Field(default=_AIR["span"], description="m")
    oswald_efficiency: Fraction = _AIR["oswald_efficiency"]


class State(Strict):
    position: Point
    velocity: Velocity | None = Field(
        default=None, description="m/s; omit to leave the heading free (must be non-zero if given)"
    )
    time: Time = Field(default=0.0, description="mission time, s")

    @field_validator("velocity")
    @classmethod
    def _moving(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        return _nonzero(v)


class WarmSegment(BaseModel):
    """A segment sent back (``warm_start``, ``warm_start_backup``): an answer's segment document as it
    came; only ``control_points`` and ``start_time`` are read."""

    model_config = ConfigDict(extra="forbid")
    control_points: tuple[Point, Point, Point]
    start_time: Time | None = None
    end_time: Time | None = None
    length: NonNegLength | None = None
    speed: NonNegLength | None = None
    min_speed: NonNegLength | None = None
    max_speed: NonNegLength | None = None


class TrajectoryObstacle(Strict):
    """Another aircraft's predicted flight: ``segments`` flown one after another from the first's
    ``start_time`` (on the plan's segment grid), the last ``lap`` of them a closed lap repeated."""

    segments: list[WarmSegment] = Field(min_length=1, max_length=MAX_BACKUP_SEGMENTS)
    lap: Count = Field(default=0, ge=0, le=MAX_BACKUP_SEGMENTS)
    radius: PositiveLength = Field(description="m to keep from it")
    radius_growth: NonNegLength = Field(default=0.0, description="m/s, from the first segment's start")


BudgetMs = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=3_600_000)]
SamplesHz = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1000)]


def sample_count(rate_hz: float, segments: int, segment_time: float) -> int:
    """Rows of ``samples`` for ``segments`` segments of ``segment_time`` s each, as
    ``uavplan``'s ``sample()`` makes them: ``ceil(segment_time * rate_hz)`` (at least 1)
    per segment, plus the end point."""
    if segments <= 0:
        return 0
    return segments * max(1, math.ceil(segment_time * rate_hz)) + 1


class GeoPosition(Strict):
    lat: float = Field(ge=-90.0, le=90.0, description="degrees")
    lon: float = Field(ge=-180.0, le=180.0, description="degrees")
    alt: float = Field(default=0.0, ge=-1e4, le=1e5, description="m above the WGS84 ellipsoid")


GEO_NOTE = (
    "With an origin, the document is geographic: start, goal, waypoint positions and obstacle "
    "centres may also be {lat, lon, alt?}, and no_fly_zones GeoJSON (see docs/guide.md#geographic-documents)."
)


def _error_loc(field: str) -> tuple[str | int, ...]:
    """``no_fly_zones.features[2].geometry`` as a pydantic location."""
    return tuple(int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", field))


#: The fields of :class:`Geographic`, which the core's documents do not have.
GEO_FIELD_NAMES = ("origin", "start_time", "altitude")


class Geographic(Strict):
    """The geographic fields a document may add; a document that uses them is made local (in
    the tangent plane at ``origin``) before its own fields are validated."""

    origin: tuple[float, float] | tuple[float, float, float] | GeoPosition | None = Field(
        default=None, description="[lat, lon, alt?] of the local frame's origin. " + GEO_NOTE
    )
    start_time: Annotated[str, Field(max_length=64)] | None = Field(
        default=None, description="RFC 3339 time of mission time 0 (geographic documents)"
    )
    altitude: float | None = Field(
        default=None, ge=-1e4, le=1e5, description="flight height above the origin, m (geographic documents)"
    )
    _local: Any = PrivateAttr(default=None)

    @model_validator(mode="wrap")
    @classmethod
    def _geographic(cls, data: Any, handler: ModelWrapValidatorHandler[Self]) -> Self:
        """A geographic document is made local before its fields are validated; what the answer
        needs to speak both frames is kept (``geographic``)."""
        from uavplan._api import _looks_geographic, with_waypoint_docs

        if isinstance(data, dict):
            data = dict(with_waypoint_docs(data))
        if not isinstance(data, dict) or not _looks_geographic(data):
            return handler(data)
        from uavplan.airspace import GeoInputError
        from uavplan.airspace.document import GEO_FIELDS, localise

        try:
            local = localise(data)
        except GeoInputError as e:
            error = PydanticCustomError("geographic", "{reason}", {"reason": e.reason})
            details = InitErrorDetails(type=error, loc=_error_loc(e.field), input=data)
            raise ValidationError.from_exception_data(cls.__name__, [details]) from None
        model = handler({**local.scenario, **{k: data[k] for k in GEO_FIELDS if k in data}})
        model._local = local
        return model

    def geographic(self) -> Any:
        """The ``LocalScenario`` of a geographic document (``None`` for a local one)."""
        return self._local


class PlanRequest(Geographic):
    """One receding-horizon window (``POST /plan``)."""

    state: State
    goal: Point = Field(description="[x, y], metres; not state.position, and outside every static obstacle")
    static_obstacles: list[StaticObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    dynamic_obstacles: list[DynamicObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    trajectory_obstacles: list[TrajectoryObstacle] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES, description="other aircraft's predicted flights"
    )
    no_fly_zones: list[NoFlyZone] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES, description="convex polygons that never move"
    )
    objective: Objective = DEFAULTS["objective"]
    limits: Limits = Field(default_factory=Limits)
    segments: Count = Field(default=DEFAULTS["segments_per_window"], ge=1, le=MAX_SEGMENTS)
    field_of_view: PositiveLength | None = Field(
        default=None,
        description="m; default: segments x max_length, plus the smallest holding pattern's diameter "
        "when backup is on (a backup must lie in the space seen)",
    )
    aircraft: Aircraft = Field(default_factory=Aircraft)
    safety_margin: NonNegLength = DEFAULTS["safety_margin"]
    start_policy: StartPolicy = DEFAULTS["start_policy"]
    guidance: GuidanceMode = Field(
        default=DEFAULTS["guidance"],
        description="shortest_path: cost-to-go around every static obstacle sent (the remembered map)",
    )
    room_to_hold: StrictBool = Field(
        default=DEFAULTS["room_to_hold"],
        description="prefer plans that end with a clear holding circle (arrives more often, costs time)",
    )
    viability_tail: Count = Field(
        default=DEFAULTS["viability_tail"],
        ge=0,
        le=MAX_VIABILITY_TAIL,
        description="unscored segments each window must also find flyable after the planned ones "
        "(against the obstacles in view), so that it does not end where no next window can go on",
    )
    backup: StrictBool = Field(
        default=DEFAULTS["backup"],
        description="every plan ends in a verified backup (a way to hold inside the space seen); "
        "false is the paper's method",
    )
    hold_horizon: HoldHorizon = Field(
        default=DEFAULTS["hold_horizon"],
        description="s the backup must stay clear of the moving obstacles known (at least one lap)",
    )
    solve_budget: SolveBudget = Field(
        default=DEFAULTS["solve_budget"],
        description="the most convex subproblems the window solves when it has a warm_start_backup "
        "to fall back on; then it answers with the best plan found, or continue (a first window has "
        "none, and only its time budget bounds it)",
    )
    warm_start: list[WarmSegment] | None = Field(
        default=None,
        max_length=MAX_SEGMENTS + MAX_VIABILITY_TAIL,
        description="the previous window's segments[1:] (then its tail) as the starting guess; to "
        "continue on the previous backup, segments[1:backup_follows] without the tail",
    )
    warm_start_backup: list[WarmSegment] | None = Field(
        default=None,
        max_length=MAX_BACKUP_SEGMENTS,
        description="the previous window's backup: when no new plan is found and warm_start followed by "
        'it still verifies from state, the answer is status "continue" with them',
    )
    resume_rescue_after: Count = Field(
        default=DEFAULTS["window_request"]["resume_rescue_after"],
        ge=0,
        le=MAX_RESUME_RESCUE_AFTER,
        description="the previous answer's resume_rescue_after: after a continue whose solve budget ran "
        "out, this window carries the rescue on where that one stopped instead of trying again the "
        "starting guesses that just failed; 0 searches afresh",
    )
    time_budget_ms: BudgetMs | None = Field(
        default=None, description="capped by the server's UAVPLAN_MAX_TIME_BUDGET_MS"
    )
    samples_hz: SamplesHz | None = Field(
        default=None,
        description=f"also return time-parameterised samples at this rate (at most {MAX_SAMPLES} in all)",
    )

    @field_validator("goal")
    @classmethod
    def _goal_elsewhere(cls, v: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        state = info.data.get("state")
        if state is not None and math.dist(v, state.position) <= GOAL_AT_START_M:
            raise ValueError(
                "equals state.position: a window that starts at its goal has nothing to plan toward"
            )
        return v

    @field_validator("samples_hz")
    @classmethod
    def _sample_count(cls, v: float | None, info: ValidationInfo) -> float | None:
        segments, limits = info.data.get("segments"), info.data.get("limits")
        if v is not None and segments is not None and limits is not None:
            n = sample_count(v, segments, limits.segment_time)
            if n > MAX_SAMPLES:
                raise ValueError(f"would give {n} samples, more than {MAX_SAMPLES}")
        return v

    def planner_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`uavplan.plan_window` (without the time budget)."""
        d = self.model_dump(exclude={"time_budget_ms", "samples_hz"}, exclude_none=True)
        return {
            "state": d["state"],
            "goal": d["goal"],
            "static_obstacles": d["static_obstacles"],
            "dynamic_obstacles": d["dynamic_obstacles"],
            "trajectory_obstacles": d["trajectory_obstacles"],
            "no_fly_zones": d["no_fly_zones"],
            "objective": d["objective"],
            "limits": d["limits"],
            "segments": d["segments"],
            "field_of_view": d.get("field_of_view"),
            "aircraft": d["aircraft"],
            "safety_margin": d["safety_margin"],
            "start_policy": d["start_policy"],
            "guidance": d["guidance"],
            "room_to_hold": d["room_to_hold"],
            "viability_tail": d["viability_tail"],
            "backup": d["backup"],
            "hold_horizon": d["hold_horizon"],
            "solve_budget": d["solve_budget"],
            "warm_start": d.get("warm_start"),
            "warm_start_backup": d.get("warm_start_backup"),
            "resume_rescue_after": d["resume_rescue_after"],
        }


class Scenario(Geographic):
    """The scenario document (as ``uavplan.scenarios`` and ``GET /scenarios/{kind}`` give it)."""

    name: Annotated[str, Field(max_length=200)] | None = None
    start: Point = _scenarios.START
    goal: Point = _scenarios.GOAL
    start_velocity: Velocity | None = None
    static_obstacles: list[StaticObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    dynamic_obstacles: list[DynamicObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    trajectory_obstacles: list[TrajectoryObstacle] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES
    )
    no_fly_zones: list[NoFlyZone] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES, description="convex polygons that never move"
    )
    waypoints: list[Waypoint] = Field(
        default_factory=list,
        max_length=MAX_WAYPOINTS,
        description="via points passed in order before the goal (receding horizon only); [x, y] and, "
        "in a geographic document, {lat, lon, radius?} are accepted too",
    )
    limits: Limits = Field(default_factory=Limits)
    segments_per_window: Count = Field(default=DEFAULTS["segments_per_window"], ge=1, le=MAX_SEGMENTS)
    objective: Objective = DEFAULTS["objective"]
    aircraft: Aircraft = Field(default_factory=Aircraft)
    field_of_view: PositiveLength | None = None
    safety_margin: NonNegLength = DEFAULTS["safety_margin"]
    start_policy: StartPolicy = DEFAULTS["start_policy"]
    guidance: GuidanceMode = DEFAULTS["guidance"]
    room_to_hold: StrictBool = DEFAULTS["room_to_hold"]
    viability_tail: Count = Field(default=DEFAULTS["viability_tail"], ge=0, le=MAX_VIABILITY_TAIL)
    backup: StrictBool = DEFAULTS["backup"]
    hold_horizon: HoldHorizon = DEFAULTS["hold_horizon"]
    solve_budget: SolveBudget = DEFAULTS["solve_budget"]
    max_steps: Count | None = Field(default=None, ge=1, le=100_000)

    @field_validator("start_velocity")
    @classmethod
    def _start_velocity_moving(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        return _nonzero(v)

    def scenario_doc(self) -> dict[str, Any]:
        """The core's scenario document (no service-only or geographic fields, no nulls)."""
        return self.model_dump(
            exclude={"mode", "time_budget_ms", "samples_hz", "format", *GEO_FIELD_NAMES},
            exclude_none=True,
        )

    def obstacle_count(self) -> int:
        return (
            len(self.static_obstacles)
            + len(self.dynamic_obstacles)
            + len(self.trajectory_obstacles)
            + len(self.no_fly_zones)
        )


#: The airspace formats a mission can be answered in (``uavplan.airspace.exports.FORMATS``).
ExportFormat = Literal["geojson", "qgc-plan", "wpl", "f3548"]
#: The media type of each.
EXPORT_MEDIA_TYPES: dict[str, str] = {
    "geojson": "application/geo+json",
    "qgc-plan": "application/json",
    "wpl": "text/plain",
    "f3548": "application/json",
}


class MissionRequest(Scenario):
    """A scenario document plus how to plan it (``POST /missions``)."""

    mode: Literal["receding_horizon", "full_knowledge"] = "receding_horizon"
    format: ExportFormat | None = Field(
        default=None,
        description="answer with the planned mission as this airspace file rather than JSON: geographic "
        "documents only (an origin), f3548 also needs start_time; see docs/guide.md#airspace-exports",
    )
    time_budget_ms: BudgetMs | None = Field(
        default=None, description="capped by the server's UAVPLAN_MAX_MISSION_TIME_BUDGET_MS"
    )
    samples_hz: SamplesHz | None = Field(
        default=None,
        description="also return time-parameterised samples of the whole committed path at this rate "
        f"(at most {MAX_SAMPLES} in all)",
    )

    @field_validator("samples_hz")
    @classmethod
    def _sample_count(cls, v: float | None, info: ValidationInfo) -> float | None:
        # The mission's length is known only once it is planned (the service checks the real
        # count then); a mission from start to goal takes at least this many segments.
        start, goal, limits = info.data.get("start"), info.data.get("goal"), info.data.get("limits")
        if v is not None and start is not None and goal is not None and limits is not None:
            k = math.ceil(math.dist(start, goal) / limits.max_length)
            n = sample_count(v, k, limits.segment_time)
            if n > MAX_SAMPLES:
                raise ValueError(
                    f"would give at least {n} samples (start to goal takes at least {k} segments of "
                    f"{limits.segment_time:g} s), more than {MAX_SAMPLES}"
                )
        return v


# --- fleets ----------------------------------------------------------------------

MAX_FLEET: int = int(DEFAULTS["max_fleet"])
AircraftId = Annotated[str, Field(min_length=1, max_length=64)]
Priority = Annotated[int, Field(strict=True, ge=-(2**31), le=2**31 - 1), BeforeValidator(_whole_number)]
AltitudeBand = Annotated[
    tuple[Coord, Coord],
    Field(description="[lower, upper], metres; bands that do not overlap are not deconflicted"),
]


def _band_ordered(v: tuple[float, float] | None) -> tuple[float, float] | None:
    if v is not None and v[0] > v[1]:
        raise ValueError(f"lower ({v[0]}) must not exceed upper ({v[1]})")
    return v


def _unique_ids(members: list[Any]) -> list[Any]:
    seen: dict[str, int] = {}
    for i, m in enumerate(members):
        if m.id in seen:
            raise ValueError(
                f'aircraft[{i}].id "{m.id}" is already aircraft[{seen[m.id]}]\'s; ids must be unique'
            )
        seen[m.id] = i
    return members


class FleetPrevious(BaseModel):
    """An aircraft's entry of the previous fleet answer, sent back as it came: only ``segments``,
    ``backup``, ``backup_lap``, ``look_ahead`` and ``short_last_segment`` are read."""

    model_config = ConfigDict(extra="allow")
    segments: list[WarmSegment] = Field(min_length=1, max_length=MAX_SEGMENTS + MAX_VIABILITY_TAIL)
    backup: list[WarmSegment] = Field(default_factory=list, max_length=MAX_BACKUP_SEGMENTS)
    backup_lap: Count = Field(default=0, ge=0, le=MAX_BACKUP_SEGMENTS)
    look_ahead: list[WarmSegment] = Field(default_factory=list, max_length=MAX_SEGMENTS + MAX_VIABILITY_TAIL)
    short_last_segment: StrictBool = False


class FleetWindowAircraft(Strict):
    id: AircraftId
    state: State
    goal: Point
    priority: Priority = Field(default=0, description="higher is planned first (ASTM F3548)")
    altitude: AltitudeBand | None = None
    objective: Objective | None = Field(default=None, description="default: the fleet's objective")
    limits: Limits | None = Field(
        default=None, description="default: the fleet's; segment_time must be the fleet's"
    )
    previous: FleetPrevious | None = Field(
        default=None, description="this aircraft's entry of the previous answer, as returned"
    )

    _ordered = field_validator("altitude")(_band_ordered)


class FleetMissionAircraft(Strict):
    id: AircraftId
    start: Point
    goal: Point
    waypoints: list[Waypoint] = Field(
        default_factory=list,
        max_length=MAX_WAYPOINTS,
        description="its via points, passed in order before its goal",
    )
    start_velocity: Velocity | None = None
    priority: Priority = Field(default=0, description="higher is planned first (ASTM F3548)")
    altitude: AltitudeBand | None = None
    objective: Objective | None = Field(default=None, description="default: the fleet's objective")
    limits: Limits | None = Field(
        default=None, description="default: the fleet's; segment_time must be the fleet's"
    )

    _ordered = field_validator("altitude")(_band_ordered)
    _moving = field_validator("start_velocity")(_nonzero)


class FleetShared(Geographic):
    """What every aircraft of a fleet shares; ``aircraft_model`` is a single document's ``aircraft``."""

    static_obstacles: list[StaticObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    dynamic_obstacles: list[DynamicObstacle] = Field(default_factory=list, max_length=HARD_MAX_OBSTACLES)
    trajectory_obstacles: list[TrajectoryObstacle] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES
    )
    no_fly_zones: list[NoFlyZone] = Field(
        default_factory=list, max_length=HARD_MAX_OBSTACLES, description="convex polygons that never move"
    )
    separation: PositiveLength = Field(
        default=DEFAULTS["separation"], description="m kept between any two aircraft, backups included"
    )
    objective: Objective = DEFAULTS["objective"]
    limits: Limits = Field(default_factory=Limits)
    field_of_view: PositiveLength | None = None
    aircraft_model: Aircraft = Field(default_factory=Aircraft)
    safety_margin: NonNegLength = DEFAULTS["safety_margin"]
    start_policy: StartPolicy = DEFAULTS["start_policy"]
    guidance: GuidanceMode = DEFAULTS["guidance"]
    room_to_hold: StrictBool = DEFAULTS["room_to_hold"]
    viability_tail: Count = Field(default=DEFAULTS["viability_tail"], ge=0, le=MAX_VIABILITY_TAIL)
    hold_horizon: HoldHorizon = DEFAULTS["hold_horizon"]
    solve_budget: SolveBudget = DEFAULTS["solve_budget"]
    time_budget_ms: BudgetMs | None = None

    def obstacle_count(self) -> int:
        return (
            len(self.static_obstacles)
            + len(self.dynamic_obstacles)
            + len(self.trajectory_obstacles)
            + len(self.no_fly_zones)
        )

    def core_doc(self) -> dict[str, Any]:
        """The core's fleet document (no service-only or geographic fields, no nulls)."""
        return self.model_dump(exclude={"time_budget_ms", *GEO_FIELD_NAMES}, exclude_none=True)


class FleetPlanRequest(FleetShared):
    """One window for every aircraft of a fleet (``POST /fleet/plan``)."""

    aircraft: list[FleetWindowAircraft] = Field(min_length=1, max_length=MAX_FLEET)
    segments: Count = Field(default=DEFAULTS["segments_per_window"], ge=1, le=MAX_SEGMENTS)

    _unique = field_validator("aircraft")(_unique_ids)


class FleetMissionRequest(FleetShared):
    """A fleet mission (``POST /fleet/missions``): one fleet window per step."""

    name: Annotated[str, Field(max_length=200)] | None = None
    aircraft: list[FleetMissionAircraft] = Field(min_length=1, max_length=MAX_FLEET)
    segments_per_window: Count = Field(default=DEFAULTS["segments_per_window"], ge=1, le=MAX_SEGMENTS)
    max_steps: Count | None = Field(default=None, ge=1, le=100_000)

    _unique = field_validator("aircraft")(_unique_ids)


# --- responses (documentation only; the core's documents pass through) -------


#: A number in an answer; null where the core's value was not finite (JSON has no NaN/inf).
Num = float | None


class Open(BaseModel):
    model_config = ConfigDict(extra="allow")


class SegmentOut(Open):
    control_points: list[list[Num]] = Field(description="[[x, y] x 3], metres")
    start_time: Num
    end_time: Num
    length: Num
    speed: Num = Field(description="mean speed, length over duration, m/s")
    min_speed: Num = Field(default=None, description="least instantaneous speed along it, m/s")
    max_speed: Num = Field(default=None, description="greatest instantaneous speed along it, m/s")


class WindowStats(Open):
    scp_iterations: int
    solves: int
    starts_tried: int
    starts_feasible: int
    solve_time_ms: Num
    solver_time_ms: Num = Field(default=None, description="of solve_time_ms, the time inside Clarabel")


class Sample(BaseModel):
    t: Num
    position: list[Num]
    velocity: list[Num]
    heading: Num = Field(description="radians, atan2(vy, vx)")


class PlanResponse(Open):
    """``status`` is "ok", "deadline" (budget cut the multi-start short; best plan so far),
    "continue" (no new plan; the request's warm_start and warm_start_backup still verify and are
    returned as ``segments`` and ``backup``) or "infeasible" (no plan clears every obstacle within the
    limits: ``segments`` is empty, ``commit`` 0 and ``reason`` says why)."""

    status: Literal["ok", "deadline", "continue", "infeasible"]
    segments: list[SegmentOut]
    tail: list[SegmentOut] = Field(
        default_factory=list,
        description=(
            "the viability tail: segments found flyable after the plan (viability_tail of them), "
            "not scored and not flown, and not in samples; empty when viability_tail is 0 or the plan "
            "arrives. Send them back after segments[1:] as the next warm start"
        ),
    )
    backup: list[SegmentOut] = Field(
        default_factory=list,
        description=(
            "the verified way to hold: it branches off after the first backup_follows segments and ends "
            "in backup_lap segments of a closed holding pattern that repeats; empty when the plan reaches "
            "the goal or backup is off. Send it back as the next window's warm_start_backup"
        ),
    )
    backup_follows: int = Field(default=0, description="segments of segments the backup follows")
    backup_lap: int = Field(default=0, description="segments in the backup's closed lap")
    resume_rescue_after: int = Field(
        default=0,
        description=(
            "on a continue answer whose solve budget ran out, where its rescue stopped: send it back "
            "as the next window's resume_rescue_after; 0 on every other answer"
        ),
    )
    commit: int
    reached_goal: bool
    room_to_hold: bool | None = Field(
        default=None,
        description=(
            "the plan reaches the goal or ends with a clear holding circle; "
            "false warns that it may lead into a pocket"
        ),
    )
    objective_value: Num
    min_clearance: Num
    stats: WindowStats | None
    reason: str | None = None
    guidance: GuidanceMode | None = Field(
        default=None,
        description=(
            "the cost-to-go this window used: the requested guidance, or paper (straight line) when "
            "the shortest-path guide could not be built within half the time budget; warnings says so"
        ),
    )
    warnings: list[str] = Field(
        default_factory=list,
        description="anything the planner did other than asked, each naming the option and the reason",
    )
    samples: list[Sample] | None = None


class MissionMetrics(Open):
    length: Num
    time: Num
    energy: Num
    min_clearance: Num = Field(description="null when nothing was in range")
    segments: int


class MissionResponse(Open):
    """``status`` is "reached_goal", "holding" (left on its verified backup with no way to the goal
    known; ``reason`` says why), "no_safe_plan" (a window found no plan and nothing safe was left to
    fly), "step_budget_exhausted" or "deadline"."""

    status: Literal["reached_goal", "holding", "no_safe_plan", "step_budget_exhausted", "deadline"]
    reached_goal: bool
    reason: str | None
    mode: Literal["receding_horizon", "full_knowledge"]
    reroutes: int = Field(
        default=0, description="corridors the stuck detector gave up (shortest_path guidance)"
    )
    segments: list[SegmentOut]
    backup: list[SegmentOut] = Field(
        default_factory=list,
        description=(
            "what the aircraft is left committed to after segments: the rest of its last plan and its "
            "backup, ending in backup_lap segments of a closed holding pattern; empty when it arrived"
        ),
    )
    backup_lap: int = Field(default=0, description="segments in the closed lap that ends backup")
    windows: list[dict[str, Any]] = Field(
        description="one per window; outcome planned, flew_previous_plan, held or failed"
    )
    metrics: MissionMetrics | None
    samples: list[Sample] | None = None
    waypoints_passed: list[dict[str, Any]] = Field(
        default_factory=list,
        description="each waypoint passed, in order: its index, the mission time of the closest "
        "approach and that distance, m",
    )
    geo: dict[str, Any] | None = Field(
        default=None,
        description="geographic documents only: origin, start_time, warnings, zone_sources and the "
        "flown path as [lat, lon, alt, t] vertices within 0.5 m of the curves",
    )


class ErrorItem(BaseModel):
    field: str | None
    reason: str


class ErrorResponse(BaseModel):
    detail: list[ErrorItem]


# --- batches of windows ---------------------------------------------------------

#: Windows one ``POST /plan/batch`` may carry (the body-size limit applies too).
MAX_BATCH_WINDOWS = 1_000


class PlanBatchRequest(Strict):
    """Independent windows, each a ``POST /plan`` request, planned across the solver threads.
    Each entry is validated on its own, so one bad window gets its own error entry and the
    rest are still planned."""

    # The items are not declared as PlanRequest: an entry that is not one is answered in its
    # own place, not by refusing the batch, so the schema must not promise the latter.
    windows: list[Any] = Field(
        min_length=1,
        max_length=MAX_BATCH_WINDOWS,
        description="each a POST /plan request (the PlanRequest schema), validated on its own: one "
        "that is not gets an error entry in its place",
    )


class BatchError(BaseModel):
    """A window of a batch that got no answer: ``status_code`` is what ``POST /plan`` would
    have answered it (422 for an invalid window or a budget too small, 503 for one whose budget
    ran out waiting for a solver thread), ``detail`` as in every error body, its fields
    prefixed ``windows.<i>.``."""

    status: Literal["error"]
    status_code: int
    detail: list[ErrorItem]


class PlanBatchResponse(BaseModel):
    """One entry per window, in the request's order: a ``POST /plan`` answer or a
    :class:`BatchError`."""

    results: list[PlanResponse | BatchError]


# --- OpenAPI examples from the paper's scenarios -------------------------------


def _window_example(doc: dict[str, Any], **extra: Any) -> dict[str, Any]:
    return {
        "state": {"position": doc["start"], "time": 0.0},
        "goal": doc["goal"],
        "static_obstacles": doc["static_obstacles"],
        "dynamic_obstacles": doc["dynamic_obstacles"],
        "objective": doc["objective"],
        **extra,
    }


def plan_examples() -> dict[str, dict[str, Any]]:
    return {
        "paper_random": {
            "summary": "Paper random field (seed 1), length objective",
            "value": _window_example(_scenarios.paper_random(1)),
        },
        "figure10_energy": {
            "summary": "Figure 10 moving obstacles, energy objective, samples at 10 Hz",
            "value": _window_example(_scenarios.figure10("paper", "energy"), samples_hz=10),
        },
        "mid_flight": {
            "summary": "Mid-flight window with a velocity and a time budget",
            "value": {
                "state": {"position": [20.0, 20.0], "velocity": [9.0, 9.0], "time": 2.0},
                "goal": [100.0, 100.0],
                "static_obstacles": [{"center": [40.0, 38.0], "radius": 6.0}],
                "objective": "time",
                "time_budget_ms": 200,
            },
        },
    }


def mission_examples() -> dict[str, dict[str, Any]]:
    return {
        "figure9": {
            "summary": "Figure 9 (three moving circles, paper velocities)",
            "value": _scenarios.figure9("paper"),
        },
        "figure10_full_knowledge": {
            "summary": "Figure 10, full-knowledge mode",
            "value": {**_scenarios.figure10("paper"), "mode": "full_knowledge"},
        },
        "paper_random": {
            "summary": "Paper random field (seed 1)",
            "value": _scenarios.paper_random(1),
        },
    }


class FleetWindowAircraftOut(Open):
    id: str
    status: Literal["planned", "flew_on", "waiting", "no_safe_plan"]
    reason: str | None
    segments: list[SegmentOut] = Field(
        description="committed, up to where the backup branches; fly the first"
    )
    backup: list[SegmentOut]
    backup_lap: int
    look_ahead: list[SegmentOut]
    reached_goal: bool
    order: int = Field(description="place in the planning order (priority, then list order)")
    traffic: int = Field(description="other aircraft it was deconflicted from")


class FleetPlanResponse(Open):
    aircraft: list[FleetWindowAircraftOut]
    separation: float


class FleetMissionAircraftOut(Open):
    id: str
    status: Literal[
        "reached_goal", "holding", "no_safe_plan", "not_departed", "step_budget_exhausted", "deadline"
    ]
    reason: str | None
    segments: list[SegmentOut]
    backup: list[SegmentOut]
    backup_lap: int
    metrics: MissionMetrics


class FleetMissionResponse(Open):
    aircraft: list[FleetMissionAircraftOut]
    separation: float
    min_separation: Num = Field(description="least distance between any two aircraft, backups included")
    closest: dict[str, Any] | None = Field(description="{pair: [id, id], distance, time}")
    steps: list[dict[str, Any]]
