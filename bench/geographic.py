"""Geographic missions (issue 19), checked apart from the product.

    python -m bench.geographic --first-seed 1001 --count 100
    python -m bench.geographic --first-seed 1001 --count 20 --side 1000

Each mission lies near a random origin (latitude within ±60°, any longitude, up to 2 km high): a
non-convex star zone with a hole across the way, a concave zone given as a MultiPolygon, and a
circle, all as GeoJSON and {lat, lon}. Each GeoJSON polygon is projected by pyproj (a topocentric
east-north-up pipeline, not pymap3d, which the product uses), and shapely tests every densely
sampled point of the flown path and its backup against it. With ``--side`` the missions are
:func:`wide_mission`'s instead, a kilometre or more across. A mission counts as arrived when it
reached its goal and its path came within each waypoint's radius, in order. The tests use seeds 1
to 21.
"""

from __future__ import annotations

import argparse
import math
import random
from typing import Any

import numpy as np
from pyproj import Transformer
from shapely.geometry import MultiPoint, Point, Polygon
from uavplan.airspace import GeoFrame


def enu(origin: tuple[float, float, float]) -> Transformer:
    lat, lon, alt = origin
    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg +xy_out=rad "
        "+step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat} +lon_0={lon} +h_0={alt}"
    )


def to_lon_lat(origin: tuple[float, float, float], ring: list[tuple[float, float]]) -> list[list[float]]:
    """Local corners as a closed GeoJSON ring, through pymap3d (how a user would draw them)."""
    frame = GeoFrame(*origin)
    out = [[frame.to_geo(x, y)[1], frame.to_geo(x, y)[0]] for x, y in ring]
    return [*out, out[0]]


def projected(origin: tuple[float, float, float], ring: list[list[float]]) -> list[tuple[float, float]]:
    t = enu(origin)
    out = []
    for lon, lat in ring:
        e, n, _ = t.transform(lat, lon, origin[2])
        out.append((e, n))
    return out


def star(cx: float, cy: float, radii: list[float], phase: float) -> list[tuple[float, float]]:
    k = len(radii)
    return [
        (cx + r * math.cos(phase + 2 * math.pi * i / k), cy + r * math.sin(phase + 2 * math.pi * i / k))
        for i, r in enumerate(radii)
    ]


def samples(segments: list[dict[str, Any]], per: int = 300) -> MultiPoint:
    pts = []
    for seg in segments:
        p = np.array(seg["control_points"], dtype=float)
        for s in np.linspace(0.0, 1.0, per):
            pts.append((1 - s) ** 2 * p[0] + 2 * s * (1 - s) * p[1] + s**2 * p[2])
    return MultiPoint(pts)


def geo_mission(seed: int) -> tuple[dict[str, Any], list[Polygon]]:
    """A mission near a random origin: a non-convex star zone with a hole across the diagonal, a
    second concave zone as a MultiPolygon, a circle, and a route of two waypoints that zigzags
    round the star, all in GeoJSON and {lat, lon}."""
    rng = random.Random(seed)
    origin = (rng.uniform(-60, 60), rng.uniform(-179, 179), rng.uniform(0, 2000))
    frame = GeoFrame(*origin)
    a = star(
        50, 50, [rng.uniform(10, 22) if i % 2 else rng.uniform(5, 9) for i in range(10)], rng.uniform(0, 6)
    )
    hole = star(50, 50, [2.5] * 6, 0.0)
    b = star(rng.uniform(20, 30), rng.uniform(65, 80), [rng.uniform(4, 9) for _ in range(7)], 0.0)
    lat, lon, _ = frame.to_geo(0.0, 0.0)
    goal_lat, goal_lon, _ = frame.to_geo(100.0, 100.0)
    via = [(rng.uniform(60, 75), rng.uniform(5, 15)), (rng.uniform(5, 18), rng.uniform(38, 50))]
    waypoints = []
    for x, y in via:
        w_lat, w_lon, _ = frame.to_geo(x, y)
        waypoints.append({"position": {"lat": w_lat, "lon": w_lon}, "radius": rng.choice([3.0, 5.0, 8.0])})
    doc = {
        "origin": list(origin),
        "start": {"lat": lat, "lon": lon},
        "goal": {"lat": goal_lat, "lon": goal_lon},
        "waypoints": waypoints,
        "static_obstacles": [
            {"center": dict(zip(("lat", "lon"), frame.to_geo(80.0, 30.0)[:2], strict=True)), "radius": 6.0}
        ],
        "no_fly_zones": {
            "type": "FeatureCollection",
            "features": [
                {
                    "type": "Feature",
                    "properties": {"name": "star"},
                    "geometry": {
                        "type": "Polygon",
                        "coordinates": [to_lon_lat(origin, a), to_lon_lat(origin, hole[::-1])],
                    },
                },
                {
                    "type": "Feature",
                    "properties": None,
                    "geometry": {"type": "MultiPolygon", "coordinates": [[to_lon_lat(origin, b[::-1])]]},
                },
            ],
        },
    }
    checked = [
        Polygon(projected(origin, to_lon_lat(origin, a)), [projected(origin, to_lon_lat(origin, hole))]),
        Polygon(projected(origin, to_lon_lat(origin, b))),
    ]
    return doc, checked


def wide_mission(seed: int, side: float) -> tuple[dict[str, Any], list[Polygon]] | None:
    """A mission across a square of ``side`` metres: four non-convex star zones with holes, ten
    circles and three waypoints at least 20 m from every zone, from one corner to the other.
    ``None`` when the draw puts the goal or a waypoint inside a circle (drawn again by the caller)."""
    rng = random.Random(seed)
    origin = (rng.uniform(-60, 60), rng.uniform(-179, 179), rng.uniform(0, 2000))
    frame = GeoFrame(*origin)

    def geo(x: float, y: float) -> dict[str, float]:
        lat, lon, _ = frame.to_geo(x, y)
        return {"lat": lat, "lon": lon}

    features, checked = [], []
    for _ in range(4):
        cx, cy = rng.uniform(0.2 * side, 0.8 * side), rng.uniform(0.2 * side, 0.8 * side)
        radii = [
            rng.uniform(0.05, 0.12) * side if i % 2 else rng.uniform(0.02, 0.05) * side for i in range(12)
        ]
        shell, hole = star(cx, cy, radii, rng.uniform(0, 6)), star(cx, cy, [0.01 * side] * 6, 0.0)
        rings = [to_lon_lat(origin, shell), to_lon_lat(origin, hole[::-1])]
        features.append(
            {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": rings}}
        )
        checked.append(Polygon(projected(origin, rings[0]), [projected(origin, to_lon_lat(origin, hole))]))
    circles = [((rng.uniform(0, side), rng.uniform(0, side)), rng.uniform(5.0, 15.0)) for _ in range(10)]
    waypoints = []
    while len(waypoints) < 3:
        x, y = rng.uniform(0, side), rng.uniform(0, side)
        if all(p.exterior.distance(Point(x, y)) > 20 and not p.contains(Point(x, y)) for p in checked):
            waypoints.append({"position": geo(x, y), "radius": 5.0})
    ends = [(0.0, 0.0), (side, side)]
    points = ends + [frame.to_local(w["position"]["lat"], w["position"]["lon"])[:2] for w in waypoints]
    if any(math.dist(c, p) <= r + 5.0 for c, r in circles for p in points):
        return None
    doc = {
        "origin": list(origin),
        "start": geo(*ends[0]),
        "goal": geo(*ends[1]),
        "waypoints": waypoints,
        "static_obstacles": [{"center": geo(*c), "radius": r} for c, r in circles],
        "no_fly_zones": {"type": "FeatureCollection", "features": features},
    }
    return doc, checked


def passes_route(doc: dict[str, Any], segments: list[dict[str, Any]]) -> bool:
    """The flown path comes within each waypoint's radius in order (positions projected by pyproj,
    the path sampled densely)."""
    t = enu(tuple(doc["origin"]))
    points = [(p.x, p.y) for p in samples(segments, 1000).geoms]
    k = 0
    for w in doc.get("waypoints", []):
        e, n, _ = t.transform(w["position"]["lat"], w["position"]["lon"], doc["origin"][2])
        while k < len(points) and math.dist(points[k], (e, n)) > w["radius"]:
            k += 1
        if k == len(points):
            return False
    return True


def main(argv: list[str] | None = None) -> int:
    import uavplan
    from uavplan.airspace.document import localise

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--first-seed", type=int, default=1001)
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument(
        "--side", type=float, default=None, help="fly wide_mission across a square this many metres wide"
    )
    args = ap.parse_args(argv)
    arrived = entered = 0
    for seed in range(args.first_seed, args.first_seed + args.count):
        drawn = geo_mission(seed) if args.side is None else wide_mission(seed, args.side)
        redraw = 0
        while drawn is None:
            redraw += 1
            drawn = wide_mission(seed + 1_000_000 * redraw, args.side or 0.0)
        doc, polygons = drawn
        result = uavplan.plan_mission(localise(doc).scenario).to_dict()
        arrived += result["status"] == "reached_goal" and passes_route(doc, result["segments"])
        path = samples(result["segments"] + result["backup"])
        bad = sum(bool(path.intersects(p.buffer(-1e-6))) for p in polygons)
        entered += bad
        if result["status"] != "reached_goal" or bad:
            print(f"seed {seed}: {result['status']} ({result['reason']}), {bad} zones entered")
    last = args.first_seed + args.count - 1
    print(
        f"seeds {args.first_seed}..{last}: {arrived}/{args.count} arrived through their route; "
        f"{entered} zone incursions"
    )
    return 0 if arrived == args.count and entered == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
