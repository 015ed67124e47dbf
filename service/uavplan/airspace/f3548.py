"""A planned path as ASTM F3548-21 operational-intent volumes, built with uas-standards' types.

The path's polyline (every vertex on the curves, every point of the curves within ``tolerance``
of it) is cut into runs of whole segments. Each run becomes one Volume4D: the run's polyline
buffered by ``margin`` (with ``margin`` > ``tolerance``, so the buffer holds every point of the
curves flown in that run), over the run's time window, between the flight altitude ∓
``vertical_margin``. Runs grow, doubling, until all outlines together have at most
:data:`MAX_VERTICES` vertices.

The buffer is drawn in local metres and its vertices mapped to WGS84: over a volume's few tens
of metres the tangent plane's distortion is far below a millimetre, well inside the margin.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from implicitdict import StringBasedDateTime
from shapely.geometry import LineString
from uas_standards.astm.f3548.v21.api import Altitude, LatLngPoint, Polygon, Time, Volume3D, Volume4D

from uavplan.airspace.frame import GeoInputError

if TYPE_CHECKING:
    from uavplan.airspace.exports import ExportOptions
    from uavplan.airspace.sampling import PathPoint

#: Straight pieces per quarter circle at the buffer's round ends and joints.
QUAD_SEGS = 2
#: ASTM F3548-21's cap on the vertices of one operational intent's volumes.
MAX_VERTICES = 10_000


def _runs(path: list[PathPoint], per_run: int) -> list[list[PathPoint]]:
    """The polyline cut at every ``per_run``-th joint, runs sharing their boundary vertex."""
    joints = [i for i, p in enumerate(path) if p.joint]
    cuts = joints[::per_run]
    if cuts[-1] != len(path) - 1:
        cuts.append(len(path) - 1)
    return [path[a : b + 1] for a, b in zip(cuts, cuts[1:], strict=False)]


def _outline(run: list[PathPoint], options: ExportOptions) -> list[tuple[float, float]]:
    """The run's buffer as (lat, lng) vertices, not closed (F3548's polygons are not)."""
    coords = [(p.x, p.y) for p in run]
    shape = LineString(coords if len(coords) > 1 else coords * 2).buffer(options.margin, quad_segs=QUAD_SEGS)
    ring = list(shape.exterior.coords)[:-1]
    return [options.origin.to_geo(x, y)[:2] for x, y in ring]


def _volume(run: list[PathPoint], options: ExportOptions) -> Volume4D:
    alt = options.flight_altitude
    vertices = [LatLngPoint(lat=lat, lng=lng) for lat, lng in _outline(run, options)]
    return Volume4D(
        volume=Volume3D(
            outline_polygon=Polygon(vertices=vertices),
            altitude_lower=Altitude(value=alt - options.vertical_margin, reference="W84", units="M"),
            altitude_upper=Altitude(value=alt + options.vertical_margin, reference="W84", units="M"),
        ),
        time_start=Time(value=StringBasedDateTime(str(options.when(run[0].t))), format="RFC3339"),
        time_end=Time(value=StringBasedDateTime(str(options.when(run[-1].t))), format="RFC3339"),
    )


def operational_intent(path: list[PathPoint], options: ExportOptions) -> list[dict[str, Any]]:
    """The Volume4D list that holds the path in space and time, plus the conformance margin."""
    if options.start_time is None:
        raise GeoInputError("start_time", "F3548 volumes need absolute times: give the mission's start_time")
    per_run = 1
    while True:
        volumes = [_volume(run, options) for run in _runs(path, per_run)]
        count = sum(len(v.volume.outline_polygon.vertices) for v in volumes)
        if count <= MAX_VERTICES or len(volumes) == 1:
            break
        per_run *= 2
    if count > MAX_VERTICES:
        raise GeoInputError(
            "segments", f"the path needs {count} vertices, over F3548's cap of {MAX_VERTICES}"
        )
    return [dict(v) for v in volumes]
