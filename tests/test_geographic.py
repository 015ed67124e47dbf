"""Geographic scenario documents (issue 19): an origin, {lat, lon} positions and GeoJSON no-fly
zones, non-convex and with holes, through the Python module and the CLI.

The check is apart from the product: each GeoJSON polygon is projected by pyproj (a topocentric
east-north-up pipeline, not pymap3d, which the product uses), and shapely tests every densely
sampled point of the flown path and its backup against it."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import pytest
import uavplan
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Polygon
from uavplan import cli
from uavplan.airspace import GeoFrame, GeoInputError
from uavplan.airspace.document import localise
from uavplan.airspace.zones import convex_pieces

from bench.geographic import enu, geo_mission, passes_route, projected, samples, star, to_lon_lat


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_a_geographic_mission_never_enters_its_non_convex_zones_by_an_independent_projection(
    seed: int,
) -> None:
    doc, polygons = geo_mission(seed)
    local = localise(doc)
    assert len(local.scenario["no_fly_zones"]) > 2, "the star and its hole must be split"
    result = local.answer(uavplan.plan_mission(local.scenario).to_dict())
    assert result["status"] == "reached_goal", result["reason"]
    assert passes_route(doc, result["segments"]), "a waypoint was missed"
    path = samples(result["segments"] + result["backup"])
    for k, polygon in enumerate(polygons):
        assert not path.intersects(polygon.buffer(-1e-6)), f"the path enters zone {k}"
    # The answer's geographic path is the local one: pyproj takes its vertices back within a
    # millimetre of points on the curves.
    t = enu(tuple(doc["origin"]))
    curve = samples(result["segments"], 2000)
    for lat, lon, alt, _ in result["geo"]["path"][::7]:
        e, n, _ = t.transform(lat, lon, alt)
        assert curve.distance(MultiPoint([(e, n)])) < 0.6  # the answer's tolerance (0.5 m) and sampling


def test_the_python_module_plans_a_geographic_document_directly() -> None:
    doc, polygons = geo_mission(7)
    d = uavplan.plan_mission(doc).to_dict()
    assert d["status"] == "reached_goal"
    assert not samples(d["segments"]).intersects(polygons[0].buffer(-1e-6))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    radii=st.lists(st.floats(4.0, 30.0), min_size=3, max_size=14),
    phase=st.floats(0.0, 6.28),
    hole=st.booleans(),
)
def test_convex_pieces_are_convex_cover_the_zone_exactly_and_the_core_accepts_them(
    radii: list[float], phase: float, hole: bool
) -> None:
    shell = star(0.0, 0.0, radii, phase)
    holes = [star(0.0, 0.0, [1.5] * 5, 0.3)] if hole and min(radii) > 3.0 else []
    polygon = Polygon(shell, holes)
    if not polygon.is_valid:
        return
    pieces = convex_pieces(polygon)
    union = Polygon()
    for p in pieces:
        piece = Polygon(p)
        assert piece.exterior.is_ccw
        assert abs(piece.convex_hull.area - piece.area) <= 1e-9 * max(1.0, piece.area)
        union = union.union(piece)
    assert union.symmetric_difference(polygon).area <= 1e-7 * polygon.area
    assert sum(Polygon(p).area for p in pieces) == pytest.approx(polygon.area, rel=1e-9)
    # Every piece is a polygon the planner takes (it refuses non-convex, flat or repeated corners).
    uavplan.plan_window(
        state={"position": [-100.0, -100.0], "velocity": [10.0, 0.0], "time": 0.0},
        goal=[-100.0, 100.0],
        no_fly_zones=[{"vertices": [list(c) for c in p]} for p in pieces],
    )


def ring(*corners: tuple[float, float]) -> list[list[float]]:
    return [list(c) for c in corners]


@pytest.mark.parametrize(
    "zones, field, reason",
    [
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [ring((8, 47), (8.001, 47), (8.001, 47.001), (8, 47))],
                        },
                    },
                    {
                        "type": "Feature",
                        "properties": {},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [ring((8, 47), (8.001, 47), (8.001, 47.001), (8, 47.001))],
                        },
                    },
                ],
            },
            "no_fly_zones.features[1]",
            "same start and end",
        ),
        (
            {
                "type": "Polygon",
                "coordinates": [ring((8, 47), (8.001, 47.001), (8.001, 47), (8, 47.001), (8, 47))],
            },
            "no_fly_zones",
            "Self-intersection",
        ),
        (
            {"type": "Polygon", "coordinates": [ring((8, 47), (8.001, 47), (8, 47))]},
            "no_fly_zones.coordinates",
            "4",
        ),
        ({"type": "Point", "coordinates": [8, 47]}, "no_fly_zones.type", "Polygon"),
        (
            {
                "type": "Feature",
                "properties": {"altitude_lower": 100, "altitude_upper": 50},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [ring((8, 47), (8.001, 47), (8.001, 47.001), (8, 47))],
                },
            },
            "no_fly_zones.properties.altitude_upper",
            "exceed",
        ),
    ],
)
def test_bad_geojson_zones_are_refused_naming_the_feature(zones: Any, field: str, reason: str) -> None:
    doc = {"origin": [47.0, 8.0], "start": [0, 0], "goal": [100, 100], "no_fly_zones": zones}
    with pytest.raises(GeoInputError) as e:
        localise(doc)
    assert e.value.field.startswith(field), e.value.field
    assert reason in e.value.reason, e.value.reason
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize(
    "doc, field",
    [
        ({"origin": [91.0, 8.0]}, "origin.lat"),
        ({"origin": [47.0, 181.0]}, "origin.lon"),
        ({"origin": [47.0, 8.0], "goal": {"lat": -90.5, "lon": 8.0}}, "goal.lat"),
        ({"origin": [47.0, 8.0], "start": {"lat": 47.0}}, "start"),
        ({"goal": {"lat": 47.0, "lon": 8.0}}, "goal"),
        ({"start_time": "2026-12-23T12:00:00Z"}, "start_time"),
        ({"origin": [47.0, 8.0], "start_time": "noon"}, "start_time"),
        ({"origin": [47.0, 8.0], "altitude": "high"}, "altitude"),
        ({"waypoints": [{"position": {"lat": 47.0, "lon": 8.0}}]}, "waypoints[0].position"),
        (
            {"static_obstacles": [{"center": {"lat": 47.0, "lon": 8.0}, "radius": 3.0}]},
            "static_obstacles[0].center",
        ),
        ({"origin": [47.0, 8.0], "waypoints": [{"lat": 47.0, "lon": 195.0}]}, "waypoints[0].position.lon"),
    ],
)
def test_bad_geographic_fields_are_refused_naming_them(doc: dict[str, Any], field: str) -> None:
    with pytest.raises(GeoInputError) as e:
        localise(doc)
    assert e.value.field == field


def test_a_wide_mission_is_warned_and_a_zone_above_the_flight_is_left_out_saying_so() -> None:
    square = ring((8.0, 47.0), (8.001, 47.0), (8.001, 47.001), (8.0, 47.001), (8.0, 47.0))
    high = {
        "type": "Feature",
        "properties": {"name": "high", "altitude_lower": 900.0, "altitude_upper": 2000.0},
        "geometry": {"type": "Polygon", "coordinates": [square]},
    }
    doc = {
        "origin": [47.0, 8.0, 400.0],
        "altitude": 100.0,
        "start": [0, 0],
        "goal": {"lat": 47.5, "lon": 8.5},
        "no_fly_zones": {"type": "FeatureCollection", "features": [high]},
    }
    local = localise(doc)
    assert local.scenario["no_fly_zones"] == []
    assert any("high" in w and "left out" in w for w in local.warnings), local.warnings
    assert any("distorts" in w for w in local.warnings), local.warnings
    # Flying inside the band, the zone applies.
    inside = localise({**doc, "altitude": 600.0, "goal": [100, 100]})
    assert len(inside.scenario["no_fly_zones"]) == 1 and inside.warnings == []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            uavplan.plan_mission(doc, time_budget_ms=1.0)
        except uavplan.PlanningError:
            pass  # out of time: the warning came before planning
    assert any("distorts" in str(w.message) for w in caught)


def test_the_cli_plans_a_geographic_file_and_exports_it_without_an_origin(
    tmp_path: Path, capsys: Any
) -> None:
    doc, polygons = geo_mission(11)
    doc["start_time"] = "2026-12-23T12:00:00Z"
    scenario, result = tmp_path / "geo.json", tmp_path / "result.json"
    scenario.write_text(json.dumps(doc))
    assert cli.main(["plan", str(scenario), "--out", str(result)]) == 0
    answer = json.loads(result.read_text())
    assert answer["geo"]["origin"]["lat"] == pytest.approx(doc["origin"][0])
    assert answer["geo"]["path"][-1][3].startswith("2026-12-23T12:00:")
    out = tmp_path / "mission.geojson"
    assert (
        cli.main(
            ["export", "--format", "geojson", "--scenario", str(scenario), str(result), "--out", str(out)]
        )
        == 0
    )
    exported = json.loads(out.read_text())
    zone_features = [f for f in exported["features"] if f["geometry"]["type"] == "Polygon"]
    assert len(zone_features) >= 3  # the pieces of both zones and the circle
    assert exported["features"][0]["properties"]["times"][0].startswith("2026-12-23T12:00:00")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**doc, "origin": [47.0, 200.0]}))
    assert cli.main(["plan", str(bad)]) == cli.EXIT_INVALID
    assert "origin.lon" in capsys.readouterr().err


def test_the_service_plans_a_geographic_mission_and_answers_in_both_frames() -> None:
    from fastapi.testclient import TestClient
    from uavplan.service.app import create_app
    from uavplan.service.settings import Settings

    client = TestClient(create_app(Settings()))
    doc, polygons = geo_mission(21)
    doc["start_time"] = "2026-12-23T12:00:00+01:00"
    r = client.post("/missions", json=doc)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "reached_goal"
    assert not samples(body["segments"] + body["backup"]).intersects(polygons[0].buffer(-1e-6))
    assert body["geo"]["start_time"] == "2026-12-23T11:00:00.000000Z"
    assert body["geo"]["zone_sources"][0].startswith("no_fly_zones.features[0]")
    for bad, field in [
        ({**doc, "origin": [47.0, 200.0]}, "origin.lon"),
        ({**doc, "start_time": "noon"}, "start_time"),
        (
            {
                **doc,
                "no_fly_zones": {
                    "type": "Polygon",
                    "coordinates": [[[8, 47], [8.001, 47.001], [8.001, 47], [8, 47.001], [8, 47]]],
                },
            },
            "no_fly_zones",
        ),
        ({k: v for k, v in doc.items() if k not in ("origin", "start_time")}, "no_fly_zones"),
        ({"start": doc["start"], "goal": [100, 100]}, "start"),
    ]:
        r = client.post("/missions", json=bad)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["field"] == field, r.json()


def test_the_service_flies_a_waypoint_route_and_refuses_a_bad_waypoint() -> None:
    from fastapi.testclient import TestClient
    from uavplan.service.app import create_app
    from uavplan.service.settings import Settings

    client = TestClient(create_app(Settings()))
    route = [[80.0, 10.0], [20.0, 90.0]]
    r = client.post(
        "/missions", json={"start": [0, 0], "goal": [100, 100], "waypoints": [{"position": p} for p in route]}
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "reached_goal"
    points = list(samples(body["segments"], 500).geoms)
    first = next(k for k, p in enumerate(points) if math.dist((p.x, p.y), route[0]) <= 5.0)
    assert any(math.dist((p.x, p.y), route[1]) <= 5.0 for p in points[first:])
    assert [p["index"] for p in body["waypoints_passed"]] == [0, 1]
    assert all(p["distance"] <= 5.0 for p in body["waypoints_passed"])
    r = client.post("/missions", json={"waypoints": [{"position": [50, 50], "radius": 0}]})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "waypoints.0.radius"
    r = client.post("/missions", json={"mode": "full_knowledge", "waypoints": [{"position": [50, 50]}]})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "waypoints", r.text


def test_the_service_answers_a_geographic_mission_as_each_airspace_file(tmp_path: Path) -> None:
    import typing

    from fastapi.testclient import TestClient
    from geojson_pydantic import FeatureCollection
    from implicitdict import ImplicitDict
    from pymavlink import mavwp
    from uas_standards.astm.f3548.v21.api import Volume4D
    from uavplan.airspace.exports import FORMATS
    from uavplan.service import schemas
    from uavplan.service.app import create_app
    from uavplan.service.settings import Settings

    assert typing.get_args(schemas.ExportFormat) == FORMATS
    client = TestClient(create_app(Settings()))
    doc, _ = geo_mission(31)
    doc["start_time"] = "2026-12-23T12:00:00Z"
    files = {}
    for fmt in FORMATS:
        r = client.post("/missions", json={**doc, "format": fmt})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"].startswith(schemas.EXPORT_MEDIA_TYPES[fmt])
        files[fmt] = r.text
    FeatureCollection.model_validate_json(files["geojson"])
    plan = json.loads(files["qgc-plan"])
    assert plan["fileType"] == "Plan" and plan["mission"]["items"][0]["command"] == 16
    wpl = tmp_path / "route.waypoints"
    wpl.write_text(files["wpl"])
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(wpl)) == len(files["wpl"].splitlines()) - 1
    volumes = [ImplicitDict.parse(v, Volume4D) for v in json.loads(files["f3548"])]
    assert volumes and all(v.time_start.value.startswith("2026-12-23T12:") for v in volumes)
    r = client.post("/missions", json={"start": [0, 0], "goal": [100, 100], "format": "geojson"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "format"
    no_time = {k: v for k, v in doc.items() if k != "start_time"}
    r = client.post("/missions", json={**no_time, "format": "f3548"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "start_time"


def test_waypoints_may_be_written_bare_or_flat_and_mean_the_same_route() -> None:
    frame = GeoFrame(47.0, 8.0, 400.0)
    (lat1, lon1, _), (lat2, lon2, _) = frame.to_geo(80.0, 10.0), frame.to_geo(20.0, 90.0)
    forms = [
        {"waypoints": [[80.0, 10.0], {"position": [20.0, 90.0], "radius": 7.0}]},
        {
            "origin": [47.0, 8.0, 400.0],
            "waypoints": [{"lat": lat1, "lon": lon1}, {"lat": lat2, "lon": lon2, "radius": 7.0}],
        },
    ]
    ends = []
    for doc in forms:
        d = uavplan.plan_mission(doc).to_dict()
        assert d["status"] == "reached_goal"
        points = [(p.x, p.y) for p in samples(d["segments"], 500).geoms]
        first = next(k for k, p in enumerate(points) if math.dist(p, (80.0, 10.0)) <= 5.0 + 1e-6)
        assert any(math.dist(p, (20.0, 90.0)) <= 7.0 + 1e-6 for p in points[first:])
        ends.append(d["metrics"]["length"])
    assert ends[0] == pytest.approx(ends[1], rel=1e-3)


def test_a_geographic_fleet_and_window_plan_in_both_frames() -> None:
    from fastapi.testclient import TestClient
    from uavplan.service.app import create_app
    from uavplan.service.settings import Settings

    doc, polygons = geo_mission(41)
    frame = GeoFrame(*doc["origin"])

    def geo(x: float, y: float) -> dict[str, float]:
        lat, lon, _ = frame.to_geo(x, y)
        return {"lat": lat, "lon": lon}

    fleet = {
        "origin": doc["origin"],
        "no_fly_zones": doc["no_fly_zones"],
        "aircraft": [
            {"id": "a", "start": geo(0, 0), "goal": geo(100, 100)},
            {"id": "b", "start": geo(100, 0), "goal": [0.0, 100.0]},
        ],
    }
    answer = uavplan.plan_fleet_mission(fleet)
    assert [a["status"] for a in answer["aircraft"]] == ["reached_goal", "reached_goal"]
    for a in answer["aircraft"]:
        path = samples(a["segments"] + a["backup"])
        assert not any(path.intersects(p.buffer(-1e-6)) for p in polygons)
    assert [g["id"] for g in answer["geo"]["aircraft"]] == ["a", "b"]
    lat, lon = answer["geo"]["aircraft"][1]["path"][-1][:2]
    assert math.dist(frame.to_local(lat, lon)[:2], (0.0, 100.0)) < 1e-6
    client = TestClient(create_app(Settings()))
    r = client.post("/fleet/missions", json=fleet)
    assert r.status_code == 200 and len(r.json()["geo"]["aircraft"]) == 2, r.text
    window = {
        "origin": doc["origin"],
        "state": {"position": geo(0, 0), "velocity": [10.0, 10.0], "time": 0.0},
        "goal": geo(100, 100),
        "no_fly_zones": doc["no_fly_zones"],
    }
    r = client.post("/plan", json=window)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["geo"]["path"] and body["geo"]["origin"]["lat"] == pytest.approx(doc["origin"][0])
    r = client.post(
        "/plan", json={**window, "state": {**window["state"], "position": {"lat": 91.0, "lon": 0.0}}}
    )
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "state.position.lat", r.text


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lat=st.floats(-70.0, 70.0),
    lon=st.floats(-179.0, 179.0),
    centre=st.tuples(st.floats(35.0, 65.0), st.floats(35.0, 65.0)),
    radius=st.floats(6.0, 16.0),
    sides=st.integers(3, 9),
    phase=st.floats(0.0, 6.28),
)
def test_a_random_convex_geojson_zone_is_never_entered_by_an_independent_projection(
    lat: float, lon: float, centre: tuple[float, float], radius: float, sides: int, phase: float
) -> None:
    origin = (lat, lon, 100.0)
    ring = to_lon_lat(origin, star(centre[0], centre[1], [radius] * sides, phase))
    frame = GeoFrame(*origin)
    goal_lat, goal_lon, _ = frame.to_geo(100.0, 100.0)
    doc = {
        "origin": list(origin),
        "start": [0.0, 0.0],
        "goal": {"lat": goal_lat, "lon": goal_lon},
        "no_fly_zones": {"type": "Polygon", "coordinates": [ring]},
    }
    d = uavplan.plan_mission(doc).to_dict()
    assert d["status"] == "reached_goal", d["reason"]
    zone = Polygon(projected(origin, ring))
    assert not samples(d["segments"] + d["backup"]).intersects(zone.buffer(-1e-6))


def test_fleet_aircraft_fly_their_own_waypoint_routes_in_both_frames() -> None:
    from fastapi.testclient import TestClient
    from uavplan.service.app import create_app
    from uavplan.service.settings import Settings

    frame = GeoFrame(47.0, 8.0, 400.0)

    def geo(x: float, y: float) -> dict[str, float]:
        lat, lon, _ = frame.to_geo(x, y)
        return {"lat": lat, "lon": lon}

    routes = {"a": [(80.0, 20.0)], "b": [(20.0, 20.0), (50.0, 60.0)]}
    fleet = {
        "origin": [47.0, 8.0, 400.0],
        "aircraft": [
            {
                "id": "a",
                "start": [0.0, 0.0],
                "goal": [100.0, 100.0],
                "waypoints": [geo(*p) for p in routes["a"]],
            },
            {
                "id": "b",
                "start": [100.0, 0.0],
                "goal": [0.0, 100.0],
                "waypoints": [list(p) for p in routes["b"]],
            },
        ],
    }
    client = TestClient(create_app(Settings()))
    r = client.post("/fleet/missions", json=fleet)
    assert r.status_code == 200, r.text
    for a in r.json()["aircraft"]:
        assert a["status"] == "reached_goal", a["reason"]
        assert [p["index"] for p in a["waypoints_passed"]] == list(range(len(routes[a["id"]])))
        points = [(p.x, p.y) for p in samples(a["segments"], 500).geoms]
        k = 0
        for w in routes[a["id"]]:
            k = next(i for i in range(k, len(points)) if math.dist(points[i], w) <= 5.0 + 1e-6)
    r = client.post("/fleet/missions", json={**fleet, "waypoints": [[50.0, 50.0]]})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "waypoints", r.text


def test_the_python_window_takes_a_geographic_state_goal_and_zones() -> None:
    doc, polygons = geo_mission(51)
    frame = GeoFrame(*doc["origin"])
    lat, lon, _ = frame.to_geo(0.0, 0.0)
    result = uavplan.plan_window(
        state={"position": {"lat": lat, "lon": lon}, "velocity": [10.0, 10.0], "time": 0.0},
        goal=doc["goal"],
        no_fly_zones=doc["no_fly_zones"],
        origin=doc["origin"],
    )
    d = result.to_dict()
    assert d["segments"][0]["control_points"][0] == pytest.approx([0.0, 0.0], abs=1e-6)
    assert not samples(d["segments"]).intersects(polygons[0].buffer(-1e-6))
    with pytest.raises(GeoInputError) as e:
        uavplan.plan_window(state={"position": [0, 0], "velocity": [10, 0]}, goal={"lat": 47.0, "lon": 8.0})
    assert e.value.field == "goal"
