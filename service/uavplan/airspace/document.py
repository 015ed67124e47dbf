"""Geographic scenario documents, made local for the planner and answered in both frames.

A scenario document is geographic when it names ``origin`` ([lat, lon], [lat, lon, alt] or
{lat, lon, alt}, degrees and m above the WGS84 ellipsoid). Then:

- ``start``, ``goal``, each waypoint's ``position`` and each obstacle's ``center`` may be
  {``lat``, ``lon``, ``alt``?} as well as local [east, north] metres;
- ``no_fly_zones`` may be GeoJSON (:mod:`uavplan.airspace.zones`);
- ``start_time`` (RFC 3339) gives the absolute time of mission time 0;
- ``altitude`` (m above the origin) is the flight's height, against which zones' altitude bands
  are judged; without it every zone applies.

:func:`localise` turns it into the planner's local document (the tangent plane at the origin,
through pymap3d) and remembers what it needs to answer in both frames (:meth:`LocalScenario.answer`).
Nothing is dropped silently: a zone whose altitude band the flight is outside of, and a mission
so wide that the tangent plane distorts it by more than :data:`PLANE_TOLERANCE_M`, each give a
warning. Velocities stay m/s east and north.
"""

from __future__ import annotations

import copy
import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any

from uavplan.airspace.exports import parse_start_time, rfc3339
from uavplan.airspace.frame import PLANE_TOLERANCE_M, GeoFrame, GeoInputError
from uavplan.airspace.sampling import sample_path
from uavplan.airspace.zones import GeoZone, is_geojson, local_pieces, parse

#: Fields of a geographic document that the planner's document does not have.
GEO_FIELDS = ("origin", "start_time", "altitude")
#: How many of the points farthest from the origin the distortion warning measures.
DISTORTION_SAMPLES = 16
#: Greatest distance, m, between the answer's geographic polyline and the planned curves.
ANSWER_TOLERANCE_M = 0.5


@dataclass
class LocalScenario:
    """A scenario document in local metres, with the frame it was made in."""

    scenario: dict[str, Any]
    frame: GeoFrame | None = None
    start_time: datetime | None = None
    altitude: float | None = None
    warnings: list[str] = field(default_factory=list)
    #: Per local no-fly zone (index for index), the GeoJSON polygon it is a piece of.
    zone_sources: list[str] = field(default_factory=list)

    def answer(self, result: Mapping[str, Any]) -> dict[str, Any]:
        """An answer with its geographic frame beside the local one: ``geo`` holds the origin,
        the start time, the warnings, the zone sources and the planned or flown path as
        [lat, lon, alt, t] vertices (within :data:`ANSWER_TOLERANCE_M` of the curves; ``t`` in
        RFC 3339 with a start time, mission seconds otherwise); a fleet's, per aircraft."""
        out = dict(result)
        if self.frame is None:
            return out
        geo: dict[str, Any] = {
            "origin": {"lat": self.frame.lat, "lon": self.frame.lon, "alt": self.frame.alt},
            "start_time": None if self.start_time is None else rfc3339(self.start_time),
            "warnings": list(self.warnings),
            "zone_sources": list(self.zone_sources),
        }
        aircraft = result.get("aircraft")
        if isinstance(aircraft, list):
            geo["aircraft"] = [
                {"id": a.get("id"), "path": self._path(a.get("segments") or [])}
                for a in aircraft
                if isinstance(a, Mapping)
            ]
        else:
            geo["path"] = self._path(result.get("segments") or [])
        out["geo"] = geo
        return out

    def _path(self, segments: list[dict[str, Any]]) -> list[list[Any]]:
        assert self.frame is not None
        up = self.altitude or 0.0
        vertices: list[list[Any]] = []
        for p in sample_path(segments, ANSWER_TOLERANCE_M) if segments else []:
            lat, lon, alt = self.frame.to_geo(p.x, p.y, up)
            when: str | float = p.t
            if self.start_time is not None:
                when = rfc3339(self.start_time + timedelta(seconds=p.t))
            vertices.append([lat, lon, alt, when])
        return vertices


def localise(doc: Mapping[str, Any]) -> LocalScenario:
    """The planner's local document for ``doc``; a document without ``origin`` is returned as is
    (GeoJSON zones and {lat, lon} positions then raise :class:`GeoInputError`, naming the field)."""
    if not isinstance(doc, Mapping):
        raise GeoInputError("scenario", "must be a mapping in the scenario-document format")
    if "origin" not in doc:
        _refuse_geo_without_origin(doc)
        return LocalScenario(dict(doc))
    frame = GeoFrame.parse(doc["origin"])
    out = {k: v for k, v in copy.deepcopy(dict(doc)).items() if k not in GEO_FIELDS}
    local = LocalScenario(out, frame, parse_start_time(doc.get("start_time")), _altitude(doc))
    points: list[tuple[str, tuple[float, float]]] = []

    for name, holder, key in _position_slots(out):
        if isinstance(holder[key], Mapping):
            xy = _geo_point(holder[key], name, frame)
            points.append((name, xy))
            holder[key] = list(xy)
    if is_geojson(out.get("no_fly_zones")):
        out["no_fly_zones"] = _local_zones(parse(out["no_fly_zones"]), local)
    local.warnings += _distortion(frame, points, out.get("no_fly_zones"))
    return local


def _refuse_geo_without_origin(doc: Mapping[str, Any]) -> None:
    for name in GEO_FIELDS[1:]:
        if name in doc:
            raise GeoInputError(name, "needs an origin [lat, lon, alt] to place the mission on the Earth")
    if is_geojson(doc.get("no_fly_zones")):
        raise GeoInputError("no_fly_zones", "GeoJSON zones need an origin [lat, lon, alt]")
    for name, holder, key in _position_slots(copy.deepcopy(dict(doc))):
        if isinstance(holder[key], Mapping):
            raise GeoInputError(name, "a {lat, lon} position needs an origin [lat, lon, alt]")


def _position_slots(doc: dict[str, Any]) -> list[tuple[str, dict[str, Any], str]]:
    """Every place of a document (scenario, window request or fleet) that holds a position: its
    name, the mapping that holds it and the key. Waypoints are first brought to their
    {position, radius} form in place."""
    from uavplan._api import waypoint_docs

    slots: list[tuple[str, dict[str, Any], str]] = []

    def at(holder: Any, key: str, name: str) -> None:
        if isinstance(holder, dict) and key in holder:
            slots.append((name, holder, key))

    def mission_points(d: dict[str, Any], prefix: str) -> None:
        at(d, "start", f"{prefix}start")
        at(d, "goal", f"{prefix}goal")
        at(d.get("state"), "position", f"{prefix}state.position")
        if isinstance(d.get("waypoints"), list):
            d["waypoints"] = waypoint_docs(d["waypoints"])
            for i, w in enumerate(d["waypoints"]):
                at(w, "position", f"{prefix}waypoints[{i}].position")

    mission_points(doc, "")
    for kind in ("static_obstacles", "dynamic_obstacles"):
        items = doc.get(kind)
        if isinstance(items, list):
            for i, o in enumerate(items):
                at(o, "center", f"{kind}[{i}].center")
    if isinstance(doc.get("aircraft"), list):  # a fleet: each aircraft's own points
        for i, a in enumerate(doc["aircraft"]):
            if isinstance(a, dict):
                mission_points(a, f"aircraft[{i}].")
    return slots


def _altitude(doc: Mapping[str, Any]) -> float | None:
    value = doc.get("altitude")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not -1e4 <= value <= 1e5:
        raise GeoInputError("altitude", f"must be metres above the origin in [-10000, 100000], got {value!r}")
    return float(value)


def _geo_point(value: Mapping[str, Any], name: str, frame: GeoFrame) -> tuple[float, float]:
    point = GeoFrame.parse(dict(value), name)
    east, north, _ = frame.to_local(point.lat, point.lon, point.alt if "alt" in value else None)
    return east, north


def _local_zones(zones: list[GeoZone], local: LocalScenario) -> list[dict[str, Any]]:
    assert local.frame is not None
    band = None
    if local.altitude is not None:
        flight = local.frame.alt + local.altitude
        band = (flight, flight)
    out = []
    for z in zones:
        label = z.source + (f" ({z.name})" if z.name else "")
        if not z.applies_to(band):
            assert z.altitude is not None
            local.warnings.append(
                f"{label}: left out, its altitude band [{z.altitude[0]:g}, {z.altitude[1]:g}] m "
                f"does not hold the flight's altitude ({band[0] if band else 0:g} m)"
            )
            continue
        for piece in local_pieces(z, local.frame):
            out.append({"vertices": [list(p) for p in piece]})
            local.zone_sources.append(label)
    return out


def _distortion(frame: GeoFrame, points: list[tuple[str, tuple[float, float]]], zones: Any) -> list[str]:
    # Local zones come as the user wrote them, not yet validated: only numeric pairs count here.
    corners = [
        ("no_fly_zones", (float(v[0]), float(v[1])))
        for z in (zones if isinstance(zones, list) else [])
        if isinstance(z, Mapping) and isinstance(z.get("vertices"), list)
        for v in z["vertices"]
        if isinstance(v, list | tuple)
        and len(v) == 2
        and all(isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in v)
    ]
    # The plane's error grows with the distance from the origin, so only the farthest points need
    # the (slow, geodesic) measure: a document's every corner would cost seconds.
    farthest = heapq.nlargest(DISTORTION_SAMPLES, points + corners, key=lambda p: math.hypot(*p[1]))
    worst = max(((frame.plane_error(*xy), name) for name, xy in farthest), default=None)
    if worst is None or worst[0] <= PLANE_TOLERANCE_M:
        return []
    return [
        f"{worst[1]}: the tangent plane at the origin distorts distances by {worst[0]:.2f} m there "
        f"(more than {PLANE_TOLERANCE_M:g} m); choose an origin nearer the mission's middle"
    ]
