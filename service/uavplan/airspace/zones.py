"""No-fly zones given as GeoJSON (RFC 7946), made into the planner's convex pieces.

``no_fly_zones`` may be a GeoJSON Polygon, MultiPolygon, Feature or FeatureCollection: [lon, lat]
order, holes allowed, either winding. geojson-pydantic checks the structure (closed rings of at
least four positions); shapely checks each polygon is valid (no self-intersection, holes inside
their shell). A Feature's optional properties give a ``name`` and an altitude band
(``altitude_lower``, ``altitude_upper``, m above the WGS84 ellipsoid).

The planner keeps clear of convex polygons exactly. A zone that is not convex, or has holes, is
split into convex pieces: shapely's constrained Delaunay triangulation covers exactly the polygon
less its holes, and neighbouring triangles are merged while their union stays convex
(Hertel–Mehlhorn), which leaves at most four times the fewest convex pieces. The pieces share
their inner edges exactly, so the planner's guide covers only the zone's true boundary.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from uavplan.airspace.frame import GeoFrame, GeoInputError

#: The GeoJSON types ``no_fly_zones`` accepts.
GEOJSON_TYPES = ("Polygon", "MultiPolygon", "Feature", "FeatureCollection")
#: Most positions all of a document's GeoJSON zones may have together: splitting is
#: superlinear in them, and a request must not buy unbounded work.
MAX_GEOJSON_POSITIONS = 20_000

Ring = list[tuple[float, float]]


@dataclass(frozen=True)
class GeoZone:
    """One GeoJSON polygon: its rings in [lon, lat], where it came from, and its properties."""

    source: str
    shell: list[tuple[float, float]]
    holes: list[list[tuple[float, float]]]
    name: str | None = None
    altitude: tuple[float, float] | None = None

    def applies_to(self, band: tuple[float, float] | None) -> bool:
        """Whether an aircraft flying in ``band`` (m, WGS84; ``None``: anywhere) can meet it."""
        if band is None or self.altitude is None:
            return True
        return band[0] <= self.altitude[1] and self.altitude[0] <= band[1]


def is_geojson(value: object) -> bool:
    """``value`` is a GeoJSON object (rather than a list of local polygons)."""
    return isinstance(value, Mapping) and "type" in value


def parse(value: Mapping[str, Any], field: str = "no_fly_zones") -> list[GeoZone]:
    """The polygons of a GeoJSON zone document, each checked valid; errors name the feature."""
    from geojson_pydantic import Feature, FeatureCollection, MultiPolygon, Polygon
    from pydantic import TypeAdapter, ValidationError

    kind = value.get("type")
    if kind not in GEOJSON_TYPES:
        raise GeoInputError(f"{field}.type", f"must be one of {', '.join(GEOJSON_TYPES)}, got {kind!r}")
    model: Any = {
        "Polygon": Polygon,
        "MultiPolygon": MultiPolygon,
        "Feature": Feature[Polygon | MultiPolygon, dict[str, Any]],
        "FeatureCollection": FeatureCollection[Feature[Polygon | MultiPolygon, dict[str, Any]]],
    }[kind]
    positions = _count_positions(value)
    if positions > MAX_GEOJSON_POSITIONS:
        raise GeoInputError(field, f"has {positions} positions, more than {MAX_GEOJSON_POSITIONS}")
    try:
        parsed = TypeAdapter(model).validate_python(dict(value))
    except ValidationError as e:
        err = e.errors()[0]
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err["loc"])
        raise GeoInputError(f"{field}{where}", str(err["msg"]).removeprefix("Value error, ")) from None
    zones = list(_zones(parsed.model_dump(), field))
    for z in zones:
        _check_valid(z)
    return zones


def _count_positions(value: object) -> int:
    """Positions ([lon, lat, ...] lists of numbers) anywhere in a JSON value, counted without
    recursion so that deep nesting cannot exhaust the stack."""
    count, stack = 0, [value]
    while stack:
        v = stack.pop()
        if isinstance(v, Mapping):
            stack.extend(v.values())
        elif isinstance(v, list):
            if v and all(isinstance(c, int | float) for c in v):
                count += 1
            else:
                stack.extend(v)
    return count


def _zones(doc: dict[str, Any], field: str) -> Iterator[GeoZone]:
    kind = doc["type"]
    if kind == "FeatureCollection":
        for k, feature in enumerate(doc["features"]):
            yield from _zones(feature, f"{field}.features[{k}]")
    elif kind == "Feature":
        props = doc.get("properties") or {}
        name, band = _properties(props, f"{field}.properties")
        geometry = doc["geometry"]
        inner = field if geometry["type"] == "Polygon" else f"{field}.geometry"
        for z in _zones(geometry, inner):
            yield GeoZone(z.source, z.shell, z.holes, name, band)
    elif kind == "MultiPolygon":
        for k, rings in enumerate(doc["coordinates"]):
            yield _polygon(rings, f"{field}.coordinates[{k}]")
    else:
        yield _polygon(doc["coordinates"], field)


def _polygon(rings: list[list[list[float]]], source: str) -> GeoZone:
    as_ring = [[(float(p[0]), float(p[1])) for p in ring[:-1]] for ring in rings]
    return GeoZone(source, as_ring[0], as_ring[1:])


def _properties(props: dict[str, Any], field: str) -> tuple[str | None, tuple[float, float] | None]:
    name = props.get("name")
    if name is not None and not isinstance(name, str):
        raise GeoInputError(f"{field}.name", "must be a string")
    low, high = props.get("altitude_lower"), props.get("altitude_upper")
    if low is None and high is None:
        return name, None
    for key, v in (("altitude_lower", low), ("altitude_upper", high)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
            raise GeoInputError(f"{field}.{key}", f"must be a number of metres, got {v!r}")
    band = (float("-inf") if low is None else float(low), float("inf") if high is None else float(high))
    if not band[0] < band[1]:
        raise GeoInputError(f"{field}.altitude_upper", "must exceed altitude_lower")
    return name, band


def _check_valid(zone: GeoZone) -> None:
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    for ring in (zone.shell, *zone.holes):
        for lon, lat in ring:
            if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
                raise GeoInputError(zone.source, f"position [{lon}, {lat}] is outside [±180, ±90] (lon, lat)")
    polygon = Polygon(zone.shell, zone.holes)
    if not polygon.is_valid:
        raise GeoInputError(zone.source, f"not a valid polygon: {explain_validity(polygon)}")
    if polygon.area <= 0.0:
        raise GeoInputError(zone.source, "the polygon has no area")


def local_pieces(zone: GeoZone, frame: GeoFrame) -> list[Ring]:
    """The zone in the tangent plane at ``frame``, as convex pieces (counter-clockwise corners)."""
    from shapely.geometry import Polygon

    def local(ring: list[tuple[float, float]]) -> Ring:
        return frame.to_local_many([lat for _, lat in ring], [lon for lon, _ in ring])

    polygon = Polygon(local(zone.shell), [local(h) for h in zone.holes])
    if not polygon.is_valid:
        raise GeoInputError(
            zone.source, "the polygon is no longer valid in the local plane (rings too close)"
        )
    return convex_pieces(polygon)


def convex_pieces(polygon: Any) -> list[Ring]:
    """Convex pieces that together are exactly ``polygon`` (a shapely Polygon, holes allowed)."""
    import shapely
    from shapely.geometry.polygon import orient

    polygon = orient(polygon, 1.0)
    if not polygon.interiors and _is_convex(_open_ring(polygon.exterior.coords)):
        return [_without_flat_corners(_open_ring(polygon.exterior.coords))]
    triangles = [
        _open_ring(orient(t, 1.0).exterior.coords)
        for t in shapely.constrained_delaunay_triangles(polygon).geoms
        if t.area > 0.0
    ]
    return [_without_flat_corners(p) for p in _merge_while_convex(triangles)]


def _open_ring(coords: Any) -> Ring:
    return [(float(x), float(y)) for x, y, *_ in list(coords)[:-1]]


def _turn(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> float:
    return (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])


def _scale(ring: Ring) -> float:
    return max(1.0, *(max(abs(x), abs(y)) for x, y in ring))


def _is_convex(ring: Ring) -> bool:
    eps = 1e-12 * _scale(ring) ** 2
    n = len(ring)
    return all(_turn(ring[k], ring[(k + 1) % n], ring[(k + 2) % n]) >= -eps for k in range(n))


def _without_flat_corners(ring: Ring) -> Ring:
    """The ring without corners where it runs straight on (the planner refuses collinear ones)."""
    eps = 1e-9 * _scale(ring) ** 2
    out = list(ring)
    k = 0
    while k < len(out) and len(out) > 3:
        n = len(out)
        if abs(_turn(out[k - 1], out[k], out[(k + 1) % n])) <= eps:
            del out[k]
        else:
            k += 1
    return out


def _merge_while_convex(triangles: list[Ring]) -> list[Ring]:
    """Hertel–Mehlhorn: one pass over the inner edges, each removed when the union of the two
    pieces it separates is convex."""
    pieces: dict[int, Ring] = dict(enumerate(triangles))
    owner: dict[tuple[tuple[float, float], tuple[float, float]], int] = {}
    for index, corners in pieces.items():
        for k in range(len(corners)):
            owner[(corners[k], corners[(k + 1) % len(corners)])] = index
    inner = [(a, b) for (a, b) in owner if (b, a) in owner and a < b]
    fresh = len(triangles)
    for a, b in inner:
        i, j = owner.get((a, b)), owner.get((b, a))
        if i is None or j is None or i == j:
            continue
        ring = pieces[i]
        union = _joined(ring, ring.index(a), pieces[j], pieces[j].index(b))
        if not _is_convex(union):
            continue
        del pieces[i], pieces[j], owner[(a, b)], owner[(b, a)]
        new, fresh = fresh, fresh + 1
        pieces[new] = union
        for k in range(len(union)):
            owner[(union[k], union[(k + 1) % len(union)])] = new
    return list(pieces.values())


def _joined(a: Ring, k: int, b: Ring, m: int) -> Ring:
    """Rings ``a`` and ``b`` joined across the edge a[k]→a[k+1], which is b[m]→b[m+1] reversed."""
    n = len(a)
    around_a = [a[(k + 1 + s) % n] for s in range(n)]  # from a[k+1] round to a[k]
    around_b = [b[(m + 2 + s) % len(b)] for s in range(len(b) - 2)]  # b's corners past the edge
    return around_a + around_b
