"""Mission files read as geographic scenario documents: QGroundControl ``.plan``, ``QGC WPL 110``
and GeoJSON.

Every importer returns a scenario document with an ``origin`` (:mod:`uavplan.airspace.document`)
and a list of warnings for what it did not carry over, so nothing is dropped silently.

**Mission items** (``.plan`` and WPL alike, MAVLink's MAV_CMD numbers from pymavlink):

- The start is the planned home position (WPL: row 0), or a TAKEOFF item's position when it
  names one.
- NAV_WAYPOINT items become ``waypoints``, their param 2 the acceptance radius (the planner's
  default, 5 m, when 0).
  LOITER and SPLINE waypoints become plain waypoints too, with a warning: the planner flies
  through them.
- The goal is a LAND item's position, or the home position after a RETURN_TO_LAUNCH, or else the
  last waypoint.
- Other commands (camera, mount, speed, servo...) are skipped with a warning; ComplexItems (surveys,
  corridors) likewise, as they are not expanded here.
- ``null`` params, which QGroundControl writes for unset ones, are taken as unset.
- The flight's ``altitude`` (m above home) is the first positioned item's. The planner is
  horizontal, so differing altitudes give a warning.

**geoFence** (``.plan``): exclusion polygons and circles become no-fly zones and no-fly circles.
An inclusion polygon, a boundary to stay inside, becomes a no-fly ring round it: a polygon one
:data:`FENCE_RING_M` wider on every side with the inclusion polygon as its hole. A plan keeps clear
of the ring, and a mission that starts inside the boundary cannot leave it without crossing the
ring. An inclusion circle becomes the polygon inscribed in it, so its ring lies within the circle.

**GeoJSON**: a FeatureCollection whose Point features carry ``properties.role`` ``start``,
``waypoint`` (optional ``radius``) or ``goal``, in the order listed, and whose Polygon and
MultiPolygon features are no-fly zones. Without Points, a LineString (as ``uavplan export --format
geojson`` writes the path) gives the start and the goal by its ends. The origin is the start, at
its altitude when the coordinates give one (else 0 m).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavplan.airspace.frame import GeoFrame, GeoInputError

#: How far, m, the no-fly ring round a geoFence inclusion boundary reaches past it.
FENCE_RING_M = 500.0
#: Sides of the polygon inscribed in an inclusion circle.
FENCE_CIRCLE_SIDES = 64


def _default_radius() -> float:
    """The planner's acceptance radius for a waypoint that names none, m."""
    from uavplan import defaults

    radius: float = defaults()["waypoint_radius"]
    return radius


@dataclass
class Imported:
    """A mission file read as a geographic scenario document, with what was not carried over."""

    scenario: dict[str, Any]
    warnings: list[str] = field(default_factory=list)


def load(path: str | Path) -> Imported:
    """The mission in ``path``, by its extension: ``.plan``, ``.waypoints`` or ``.txt`` (WPL),
    ``.geojson``, or ``.json`` (a scenario document, or a QGroundControl plan by its fileType)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise GeoInputError("path", f"cannot read {p}: {e.strerror or e}") from None
    suffix = p.suffix.lower()
    if suffix in (".waypoints", ".txt", ".wpl") or text.startswith("QGC WPL"):
        return from_wpl(p)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise GeoInputError("path", f"{p} is not valid JSON: {e}") from None
    if not isinstance(doc, dict):
        raise GeoInputError("path", f"{p} must hold a JSON object")
    if suffix == ".plan" or doc.get("fileType") == "Plan":
        return from_qgc_plan(doc)
    if suffix == ".geojson" or doc.get("type") == "FeatureCollection":
        return from_geojson(doc)
    return Imported(doc)


@dataclass
class _Item:
    """A mission item: its MAV_CMD, frame, params 1-4 and position (lat, lon, alt), each may be unset."""

    where: str
    command: int
    frame: int
    params: list[float | None]
    lat: float | None
    lon: float | None
    alt: float | None

    def point(self) -> dict[str, float] | None:
        """Its position as {lat, lon}; ``None`` when unset (null, or 0, 0 as autopilots write it)."""
        if self.lat is None or self.lon is None or (self.lat == 0 and self.lon == 0):
            return None
        return {"lat": self.lat, "lon": self.lon}


def _number(value: object, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise GeoInputError(where, f"must be a finite number or null, got {value!r}")
    return float(value)


def from_qgc_plan(doc: Mapping[str, Any]) -> Imported:
    """A QGroundControl plan file (version 1, mission version 2)."""
    mission = doc.get("mission")
    if not isinstance(mission, Mapping) or not isinstance(mission.get("items"), list):
        raise GeoInputError("mission.items", "a .plan file needs mission.items")
    home = mission.get("plannedHomePosition")
    if not isinstance(home, list) or len(home) < 2:
        raise GeoInputError("mission.plannedHomePosition", "must be [lat, lon, alt]")
    warnings: list[str] = []
    items = []
    for k, item in enumerate(mission["items"]):
        where = f"mission.items[{k}]"
        if not isinstance(item, Mapping):
            raise GeoInputError(where, "must be an object")
        if item.get("type") != "SimpleItem":
            warnings.append(
                f"{where}: skipped a {item.get('complexItemType', item.get('type'))} item (not expanded)"
            )
            continue
        params = item.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise GeoInputError(f"{where}.params", "must list 7 params")
        values = [_number(v, f"{where}.params[{i}]") for i, v in enumerate(params)]
        command = item.get("command")
        if not isinstance(command, int) or isinstance(command, bool):
            raise GeoInputError(f"{where}.command", "must be a MAV_CMD number")
        frame = item.get("frame", 3)
        items.append(_Item(where, command, int(frame), values[:4], values[4], values[5], values[6]))
    scenario, more = _scenario(_home(home, "mission.plannedHomePosition"), items)
    warnings += more
    fence = doc.get("geoFence")
    if isinstance(fence, Mapping):
        _fence(fence, scenario, warnings)
    return Imported(scenario, warnings)


def _home(value: Sequence[Any], where: str) -> GeoFrame:
    alt = _number(value[2], f"{where}[2]") if len(value) > 2 else 0.0
    return GeoFrame.parse([value[0], value[1], alt or 0.0], where)


def from_wpl(path: Path) -> Imported:
    """A ``QGC WPL 110`` file, read by pymavlink's mission loader: row 0 is home."""
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    try:
        count = loader.load(str(path))
    except Exception as e:  # pymavlink raises bare Exceptions for malformed rows
        raise GeoInputError("path", f"{path} is not a QGC WPL 110 file: {e}") from None
    if count < 1:
        raise GeoInputError("path", f"{path} lists no home row")
    rows = [loader.wp(i) for i in range(count)]
    home = GeoFrame.parse([rows[0].x, rows[0].y, rows[0].z], "row 0 (home)")
    items = [
        _Item(
            f"row {i}", int(r.command), int(r.frame), [r.param1, r.param2, r.param3, r.param4], r.x, r.y, r.z
        )
        for i, r in enumerate(rows[1:], start=1)
    ]
    scenario, warnings = _scenario(home, items)
    return Imported(scenario, warnings)


def _scenario(home: GeoFrame, items: list[_Item]) -> tuple[dict[str, Any], list[str]]:
    from pymavlink.dialects.v20 import common as mav

    waypoint_like = {
        mav.MAV_CMD_NAV_WAYPOINT,
        mav.MAV_CMD_NAV_SPLINE_WAYPOINT,
        mav.MAV_CMD_NAV_LOITER_UNLIM,
        mav.MAV_CMD_NAV_LOITER_TURNS,
        mav.MAV_CMD_NAV_LOITER_TIME,
        mav.MAV_CMD_NAV_LOITER_TO_ALT,
    }
    warnings: list[str] = []
    start: dict[str, float] = {"lat": home.lat, "lon": home.lon}
    waypoints: list[dict[str, Any]] = []
    goal: dict[str, float] | None = None
    altitudes: list[float] = []
    for item in items:
        if item.point() is not None and item.alt is not None:
            relative = item.frame in (
                mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            )
            altitudes.append(item.alt if relative else item.alt - home.alt)
        point = item.point()
        if item.command == mav.MAV_CMD_NAV_TAKEOFF:
            if point is not None:
                start = point
        elif item.command in waypoint_like and point is not None:
            if item.command != mav.MAV_CMD_NAV_WAYPOINT:
                warnings.append(f"{item.where}: MAV_CMD {item.command} flown through as a plain waypoint")
            radius = item.params[1] if item.command == mav.MAV_CMD_NAV_WAYPOINT else None
            waypoints.append({"position": point, "radius": radius or _default_radius()})
        elif item.command == mav.MAV_CMD_NAV_LAND:
            goal = point or goal
        elif item.command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            goal = {"lat": home.lat, "lon": home.lon}
        else:
            warnings.append(f"{item.where}: skipped MAV_CMD {item.command} (not a navigation command)")
    if goal is None:
        if not waypoints:
            raise GeoInputError("mission", "names no waypoint, landing or return to launch: nowhere to go")
        goal = waypoints.pop()["position"]
    if altitudes and max(altitudes) - min(altitudes) > 1.0:
        warnings.append(
            f"altitudes range over [{min(altitudes):g}, {max(altitudes):g}] m above home; "
            f"the planner is horizontal and flies at {altitudes[0]:g} m"
        )
    scenario: dict[str, Any] = {
        "origin": [home.lat, home.lon, home.alt],
        "start": start,
        "goal": goal,
        "waypoints": waypoints,
    }
    if altitudes:
        scenario["altitude"] = altitudes[0]
    return scenario, warnings


def _fence(fence: Mapping[str, Any], scenario: dict[str, Any], warnings: list[str]) -> None:
    features: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    for k, entry in enumerate(fence.get("polygons") or []):
        where = f"geoFence.polygons[{k}]"
        ring = [[_coord(p, 1, where), _coord(p, 0, where)] for p in entry.get("polygon") or []]
        if len(ring) < 3:
            raise GeoInputError(f"{where}.polygon", "needs at least 3 corners")
        if entry.get("inclusion"):
            features.append(_feature(_keep_in_ring(ring), f"keep-in boundary {k}"))
        else:
            features.append(_feature([[*ring, ring[0]]], f"exclusion polygon {k}"))
    for k, entry in enumerate(fence.get("circles") or []):
        where = f"geoFence.circles[{k}]"
        circle = entry.get("circle") or {}
        center, radius = circle.get("center"), _number(circle.get("radius"), f"{where}.circle.radius")
        if not isinstance(center, list) or len(center) < 2 or radius is None or radius <= 0:
            raise GeoInputError(f"{where}.circle", "needs a center [lat, lon] and a positive radius")
        if entry.get("inclusion"):
            frame = GeoFrame(float(center[0]), float(center[1]))
            ring = []
            for i in range(FENCE_CIRCLE_SIDES):
                a = 2 * math.pi * i / FENCE_CIRCLE_SIDES
                lat, lon, _ = frame.to_geo(radius * math.cos(a), radius * math.sin(a))
                ring.append([lon, lat])
            features.append(_feature(_keep_in_ring(ring), f"keep-in circle {k}"))
        else:
            circles.append({"center": {"lat": float(center[0]), "lon": float(center[1])}, "radius": radius})
    if features:
        scenario["no_fly_zones"] = {"type": "FeatureCollection", "features": features}
    if circles:
        scenario["static_obstacles"] = circles


def _coord(p: object, i: int, where: str) -> float:
    if not isinstance(p, list) or len(p) < 2:
        raise GeoInputError(where, f"corners must be [lat, lon], got {p!r}")
    v = _number(p[i], where)
    if v is None:
        raise GeoInputError(where, "a corner may not be null")
    return v


def _feature(rings: list[list[list[float]]], name: str) -> dict[str, Any]:
    return {
        "type": "Feature",
        "properties": {"name": name},
        "geometry": {"type": "Polygon", "coordinates": rings},
    }


def _keep_in_ring(ring: list[list[float]]) -> list[list[list[float]]]:
    """The no-fly ring round a keep-in boundary ([lon, lat] corners): a box FENCE_RING_M wider on
    every side (in the tangent plane at the boundary's first corner), with the boundary as its hole."""
    frame = GeoFrame(ring[0][1], ring[0][0])
    local = [frame.to_local(lat, lon)[:2] for lon, lat in ring]
    xs, ys = [p[0] for p in local], [p[1] for p in local]
    w, e = min(xs) - FENCE_RING_M, max(xs) + FENCE_RING_M
    s, n = min(ys) - FENCE_RING_M, max(ys) + FENCE_RING_M
    box = []
    for x, y in ((w, s), (e, s), (e, n), (w, n), (w, s)):
        lat, lon, _ = frame.to_geo(x, y)
        box.append([lon, lat])
    return [box, [*ring, ring[0]]]


def from_geojson(doc: Mapping[str, Any]) -> Imported:
    """A GeoJSON FeatureCollection mission (module comment)."""
    features = doc.get("features")
    if doc.get("type") != "FeatureCollection" or not isinstance(features, list):
        raise GeoInputError("type", "a GeoJSON mission must be a FeatureCollection")
    warnings: list[str] = []
    start = goal = None
    waypoints: list[dict[str, Any]] = []
    zones: list[Any] = []
    line: list[Any] | None = None
    start_alt = 0.0
    for k, f in enumerate(features):
        where = f"features[{k}]"
        geometry = (f or {}).get("geometry") or {}
        kind, props = geometry.get("type"), (f.get("properties") or {})
        if kind == "Point":
            lon, lat = geometry["coordinates"][:2]
            point = {"lat": lat, "lon": lon}
            role = props.get("role")
            if role == "start":
                start = point
                start_alt = float(geometry["coordinates"][2]) if len(geometry["coordinates"]) > 2 else 0.0
            elif role == "goal":
                goal = point
            elif role == "waypoint":
                waypoints.append({"position": point, "radius": props.get("radius", _default_radius())})
            else:
                warnings.append(f"{where}: a Point without role start, waypoint or goal, skipped")
        elif kind in ("Polygon", "MultiPolygon"):
            zones.append(f)
        elif kind == "LineString":
            line = geometry.get("coordinates")
        else:
            warnings.append(f"{where}: skipped a {kind} feature")
    if start is None and goal is None and line:
        start, goal = ({"lat": p[1], "lon": p[0]} for p in (line[0], line[-1]))
        start_alt = float(line[0][2]) if len(line[0]) > 2 else 0.0
        warnings.append("the start and goal are the LineString's ends; its inner vertices are not waypoints")
    if start is None or goal is None:
        raise GeoInputError("features", "needs Points with role start and goal (or a LineString path)")
    scenario: dict[str, Any] = {
        "origin": [start["lat"], start["lon"], start_alt],
        "start": start,
        "goal": goal,
        "waypoints": waypoints,
    }
    if zones:
        scenario["no_fly_zones"] = {"type": "FeatureCollection", "features": zones}
    return Imported(scenario, warnings)
