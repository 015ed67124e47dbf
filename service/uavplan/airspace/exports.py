"""A planned mission in the airspace's formats: GeoJSON, QGroundControl ``.plan``, ``QGC WPL
110`` and ASTM F3548-21 operational-intent volumes.

Every format is built from the same two things: the path flown (the answer's ``segments``) as a
polyline whose vertices lie on the curves and which stays within ``tolerance`` of them
(:mod:`uavplan.airspace.sampling`), and the frame that maps local metres to WGS84
(:class:`~uavplan.airspace.frame.GeoFrame`). The aircraft flies at a constant ``altitude`` above
the origin (the planner is horizontal), so every exported altitude is the origin's ellipsoidal
altitude plus ``altitude``, or that height relative to home where a format asks for it.

Times are mission seconds, or absolute from ``start_time`` when it is given; F3548 volumes need
absolute times, so that format requires it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

from uavplan.airspace.f3548 import operational_intent
from uavplan.airspace.frame import GeoFrame, GeoInputError
from uavplan.airspace.sampling import PathPoint, sample_path

#: MAVLink's MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL and MAV_FRAME_GLOBAL_RELATIVE_ALT.
NAV_WAYPOINT, FRAME_GLOBAL, FRAME_RELATIVE_ALT = 16, 0, 3
#: MAVLink's MAV_AUTOPILOT_GENERIC and MAV_TYPE_FIXED_WING, as QGroundControl records them.
FIRMWARE_GENERIC, VEHICLE_FIXED_WING = 0, 1
#: Sides of the polygon a no-fly circle is drawn as in GeoJSON (it circumscribes the circle).
CIRCLE_SIDES = 32


@dataclass(frozen=True)
class ExportOptions:
    """How a mission is exported. Distances in metres."""

    origin: GeoFrame
    #: Height of the flight above the origin.
    altitude: float = 50.0
    #: Absolute time of mission time 0 (timezone-aware); ``None`` exports mission seconds.
    start_time: datetime | None = None
    #: Greatest distance between the exported polyline and the planned curves.
    tolerance: float = 0.5
    #: Acceptance radius of each exported waypoint.
    acceptance_radius: float = 5.0
    #: F3548 conformance margin around the path, horizontal and vertical.
    margin: float = 5.0
    vertical_margin: float = 10.0
    #: The mission's no-fly circles ({"center": [x, y], "radius": r}, local metres).
    static_obstacles: Sequence[dict[str, Any]] = field(default_factory=list)
    #: The mission's no-fly polygons ({"vertices": [[x, y], ...]}, local metres).
    no_fly_zones: Sequence[dict[str, Any]] = field(default_factory=list)

    def check(self) -> None:
        for name in ("altitude", "tolerance", "acceptance_radius", "margin", "vertical_margin"):
            v = getattr(self, name)
            if not math.isfinite(v) or (name != "altitude" and v <= 0):
                raise GeoInputError(name, f"must be a positive finite number, got {v!r}")
        if self.margin <= self.tolerance:
            raise GeoInputError(
                "margin", f"must exceed the tolerance ({self.tolerance:g} m) for the volumes to hold the path"
            )
        if self.start_time is not None and self.start_time.utcoffset() is None:
            raise GeoInputError("start_time", "must name its timezone (RFC 3339)")

    @property
    def flight_altitude(self) -> float:
        """The flight's altitude above the WGS84 ellipsoid."""
        return self.origin.alt + self.altitude

    def when(self, t: float) -> str | float:
        """Mission time ``t`` as RFC 3339 from ``start_time``, or as mission seconds."""
        if self.start_time is None:
            return t
        return rfc3339(self.start_time + timedelta(seconds=t))


def rfc3339(moment: datetime) -> str:
    """``moment`` in UTC as RFC 3339 with a 'Z' (as F3548 requires)."""
    return moment.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def export(result: dict[str, Any], fmt: str, options: ExportOptions) -> str:
    """The text of mission ``result`` (a mission answer's dict) in format ``fmt``."""
    if fmt not in WRITERS:
        raise GeoInputError("format", f"must be one of {', '.join(FORMATS)}, got {fmt!r}")
    options.check()
    segments = result.get("segments") or []
    if not segments:
        raise GeoInputError("segments", "the mission flew no segment: there is no path to export")
    path = sample_path(segments, options.tolerance)
    out = WRITERS[fmt](path, options)
    return out if isinstance(out, str) else json.dumps(out, indent=2) + "\n"


def _lat_lon(options: ExportOptions, x: float, y: float) -> tuple[float, float]:
    lat, lon, _ = options.origin.to_geo(x, y)
    return lat, lon


def _circle_ring(options: ExportOptions, o: dict[str, Any]) -> list[list[float]]:
    """A closed [lon, lat] ring circumscribing no-fly circle ``o``."""
    (cx, cy), r = o["center"], float(o["radius"])
    reach = r / math.cos(math.pi / CIRCLE_SIDES)
    ring = []
    for k in range(CIRCLE_SIDES + 1):
        a = 2 * math.pi * (k % CIRCLE_SIDES) / CIRCLE_SIDES
        lat, lon = _lat_lon(options, cx + reach * math.cos(a), cy + reach * math.sin(a))
        ring.append([lon, lat])
    return ring


def geojson(path: list[PathPoint], options: ExportOptions) -> dict[str, Any]:
    """RFC 7946 FeatureCollection: the path as a LineString [lon, lat, alt] with each vertex's
    time in ``times``, each no-fly circle as a Polygon that circumscribes it, and each no-fly
    zone as a Polygon."""
    alt = options.flight_altitude
    coords = [[lon, lat, alt] for lat, lon in (_lat_lon(options, p.x, p.y) for p in path)]
    features: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {
                "name": "planned path",
                "times": [options.when(p.t) for p in path],
                "time_reference": "RFC 3339" if options.start_time else "mission seconds",
                "tolerance_m": options.tolerance,
            },
        }
    ]
    for i, o in enumerate(options.static_obstacles):
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [_circle_ring(options, o)]},
                "properties": {
                    "name": f"static_obstacles[{i}]",
                    "kind": "no_fly_zone",
                    "radius_m": o["radius"],
                },
            }
        )
    for i, z in enumerate(options.no_fly_zones):
        ring = [[lon, lat] for lat, lon in (_lat_lon(options, x, y) for x, y in z["vertices"])]
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
                "properties": {"name": f"no_fly_zones[{i}]", "kind": "no_fly_zone"},
            }
        )
    return {"type": "FeatureCollection", "features": features}


def _mean_speed(path: list[PathPoint]) -> float:
    length = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(path, path[1:], strict=False))
    duration = path[-1].t - path[0].t
    return length / duration if duration > 0 else 0.0


def qgc_plan(path: list[PathPoint], options: ExportOptions) -> dict[str, Any]:
    """QGroundControl plan file (version 1, mission version 2): home at the path's start, one
    NAV_WAYPOINT SimpleItem per polyline vertex after it (height relative to home), and the
    no-fly circles and zones as geoFence exclusion circles and polygons."""
    home_lat, home_lon = _lat_lon(options, path[0].x, path[0].y)
    items = []
    for k, p in enumerate(path[1:]):
        lat, lon = _lat_lon(options, p.x, p.y)
        items.append(
            {
                "type": "SimpleItem",
                "autoContinue": True,
                "command": NAV_WAYPOINT,
                "doJumpId": k + 1,
                "frame": FRAME_RELATIVE_ALT,
                "params": [0, options.acceptance_radius, 0, None, lat, lon, options.altitude],
                "AMSLAltAboveTerrain": None,
                "Altitude": options.altitude,
                "AltitudeMode": 1,
            }
        )
    circles = []
    for o in options.static_obstacles:
        lat, lon = _lat_lon(options, *o["center"])
        circles.append(
            {"circle": {"center": [lat, lon], "radius": o["radius"]}, "inclusion": False, "version": 1}
        )
    polygons = [
        {
            "polygon": [list(_lat_lon(options, x, y)) for x, y in z["vertices"]],
            "inclusion": False,
            "version": 1,
        }
        for z in options.no_fly_zones
    ]
    speed = _mean_speed(path)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uavplan",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_GENERIC,
            "vehicleType": VEHICLE_FIXED_WING,
            "cruiseSpeed": speed,
            "hoverSpeed": speed,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [home_lat, home_lon, options.origin.alt],
            "items": items,
        },
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "rallyPoints": {"version": 2, "points": []},
    }


def wpl(path: list[PathPoint], options: ExportOptions) -> str:
    """``QGC WPL 110`` text: home (sequence 0, absolute altitude), then one NAV_WAYPOINT per
    polyline vertex after the start, height relative to home."""
    home_lat, home_lon = _lat_lon(options, path[0].x, path[0].y)
    rows = ["QGC WPL 110", _wpl_row(0, 1, FRAME_GLOBAL, 0.0, home_lat, home_lon, options.origin.alt)]
    for k, p in enumerate(path[1:]):
        lat, lon = _lat_lon(options, p.x, p.y)
        rows.append(
            _wpl_row(k + 1, 0, FRAME_RELATIVE_ALT, options.acceptance_radius, lat, lon, options.altitude)
        )
    return "\n".join(rows) + "\n"


def _wpl_row(seq: int, current: int, frame: int, accept: float, lat: float, lon: float, alt: float) -> str:
    fields = [
        seq,
        current,
        frame,
        NAV_WAYPOINT,
        0,
        accept,
        0,
        0,
        f"{lat:.10f}",
        f"{lon:.10f}",
        f"{alt:.3f}",
        1,
    ]
    return "\t".join(str(f) for f in fields)


#: Each format :func:`export` writes, by name, and its writer.
WRITERS: dict[str, Callable[[list[PathPoint], ExportOptions], Any]] = {
    "geojson": geojson,
    "qgc-plan": qgc_plan,
    "wpl": wpl,
    "f3548": operational_intent,
}
#: The formats' names.
FORMATS = tuple(WRITERS)


def parse_start_time(value: datetime | str | None) -> datetime | None:
    """A start time given as a timezone-aware datetime or an RFC 3339 string."""
    if value is None or isinstance(value, datetime):
        return value
    try:
        moment = datetime.fromisoformat(value)
    except (TypeError, ValueError):
        raise GeoInputError("start_time", f"must be an RFC 3339 time, got {value!r}") from None
    if moment.utcoffset() is None:
        raise GeoInputError("start_time", f"must name its timezone (RFC 3339), got {value!r}")
    return moment


def export_mission(
    result: Any,
    fmt: str,
    *,
    origin: GeoFrame | Sequence[float] | dict[str, float] | None = None,
    start_time: datetime | str | None = None,
    scenario: dict[str, Any] | None = None,
    static_obstacles: Sequence[dict[str, Any]] | None = None,
    no_fly_zones: Sequence[dict[str, Any]] | None = None,
    **settings: float,
) -> str:
    """Mission ``result`` (a ``MissionResult`` or its dict) as the text of ``fmt`` (one of
    :data:`FORMATS`), positions in WGS84 from ``origin`` ([lat, lon, alt] of the local frame's
    origin), with the mission's ``static_obstacles`` and ``no_fly_zones`` (local metres) as
    exclusion zones where the format has them. ``settings`` are :class:`ExportOptions`' distances
    (``altitude``, ``tolerance``, ``acceptance_radius``, ``margin``, ``vertical_margin``).

    What is not given comes from ``scenario``, the mission's document when it is geographic (its
    origin, start time, altitude, circles and zones), and then from the answer's own ``geo`` block
    (its origin and start time). Raises :class:`GeoInputError`, a ``ValueError``, naming the bad
    input."""
    unknown = set(settings) - {"altitude", "tolerance", "acceptance_radius", "margin", "vertical_margin"}
    if unknown:
        raise GeoInputError(sorted(unknown)[0], "unknown export setting")
    doc = result if isinstance(result, dict) else result.to_dict()
    answered = doc.get("geo") or {}
    local = None
    if scenario is not None:
        from uavplan.airspace.document import localise

        local = localise(scenario)
        if local.altitude is not None:
            settings.setdefault("altitude", local.altitude)
    if origin is None:
        origin = local.frame if local is not None and local.frame is not None else answered.get("origin")
    if origin is None:
        raise GeoInputError("origin", "needed: neither the scenario nor the result names an origin")
    if start_time is None:
        start_time = local.start_time if local is not None else None
        start_time = start_time or answered.get("start_time")
    frame = origin if isinstance(origin, GeoFrame) else GeoFrame.parse(origin)
    shared = local.scenario if local is not None else {}
    options = ExportOptions(
        origin=frame,
        start_time=parse_start_time(start_time),
        static_obstacles=list(
            shared.get("static_obstacles", []) if static_obstacles is None else static_obstacles
        ),
        no_fly_zones=list(shared.get("no_fly_zones", []) if no_fly_zones is None else no_fly_zones),
        **{k: float(v) for k, v in settings.items()},
    )
    return export(doc, fmt, options)
