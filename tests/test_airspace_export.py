"""Exports of a planned mission (issue 19): each file read back by an independent reader.

pymavlink's mission loader reads the WPL, uas-standards' types parse the F3548 volumes, and
geojson-pydantic validates the GeoJSON; the planned curves are sampled here, apart from the
exporter's own polyline, and every sample must lie in an F3548 volume whose time window holds
its time (shapely, in degrees). The frame itself is checked against the geodesic distance.
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import uavplan
from geojson_pydantic import FeatureCollection
from implicitdict import ImplicitDict
from pymap3d.vincenty import vdist
from pymavlink import mavwp
from shapely.geometry import Point, Polygon
from uas_standards.astm.f3548.v21.api import Volume4D
from uavplan import cli, scenarios
from uavplan.airspace.sampling import sample_path

ORIGIN = [47.3977, 8.5456, 488.0]
START = "2026-12-17T12:00:00Z"


@pytest.fixture(scope="module")
def mission() -> tuple[dict[str, Any], dict[str, Any]]:
    scenario = scenarios.default_scenario()
    result = uavplan.plan_mission(scenario).to_dict()
    assert result["status"] == "reached_goal"
    return scenario, result


def curve_samples(segments: list[dict[str, Any]], per_segment: int = 60) -> list[tuple[float, float, float]]:
    """(t, x, y) along every planned curve, evaluated here from the Bernstein form."""
    out = []
    for seg in segments:
        p = np.array(seg["control_points"], dtype=float)
        t0, t1 = seg["start_time"], seg["end_time"]
        for s in np.linspace(0.0, 1.0, per_segment):
            x, y = (1 - s) ** 2 * p[0] + 2 * s * (1 - s) * p[1] + s**2 * p[2]
            out.append((t0 + s * (t1 - t0), float(x), float(y)))
    return out


def test_the_frame_keeps_plane_distances_geodesic_and_round_trips() -> None:
    frame = uavplan.GeoFrame.parse(ORIGIN)
    for east, north in [(120.0, 0.0), (0.0, -300.0), (700.0, 650.0)]:
        lat, lon, alt = frame.to_geo(east, north)
        geodesic, _ = vdist(ORIGIN[0], ORIGIN[1], lat, lon)
        # The plane lies at the origin's altitude: its distances are those on the ellipsoid
        # scaled by (R + h)/R (the radius of curvature varies by 1%, a fraction of a millimetre).
        at_height = float(geodesic) * (1 + ORIGIN[2] / 6_371_000.0)
        assert abs(math.hypot(east, north) - at_height) < 0.005
        back = frame.to_local(lat, lon, alt)
        assert math.hypot(back[0] - east, back[1] - north) < 1e-6
    assert frame.plane_error(700.0, 650.0) < 0.01


@pytest.mark.parametrize(
    ("origin", "field"),
    [
        ([91.0, 8.0], "origin.lat"),
        ([47.0, -180.5], "origin.lon"),
        ({"lat": 1.0}, "origin"),
        ([1.0], "origin"),
    ],
)
def test_an_origin_out_of_range_is_refused_naming_the_field(origin: Any, field: str, mission: Any) -> None:
    _, result = mission
    with pytest.raises(uavplan.GeoInputError) as e:
        uavplan.export(result, "geojson", origin=origin)
    assert isinstance(e.value, ValueError)
    assert e.value.field == field


def test_the_polyline_stays_within_its_tolerance_of_the_curves(mission: Any) -> None:
    _, result = mission
    tol = 0.25
    path = sample_path(result["segments"], tol)
    for t, x, y in curve_samples(result["segments"]):
        k = max(0, min(len(path) - 2, int(np.searchsorted([p.t for p in path], t)) - 1))
        a, b = np.array([path[k].x, path[k].y]), np.array([path[k + 1].x, path[k + 1].y])
        # distance from the sample to its chord (the one spanning its time)
        u = np.clip(np.dot([x, y] - a, b - a) / max(np.dot(b - a, b - a), 1e-18), 0.0, 1.0)
        assert np.linalg.norm(a + u * (b - a) - [x, y]) <= tol + 1e-9


def test_the_wpl_loads_with_pymavlink_and_follows_the_path(mission: Any, tmp_path: Path) -> None:
    _, result = mission
    text = uavplan.export(result, "wpl", origin=ORIGIN, altitude=60.0, tolerance=0.5)
    f = tmp_path / "mission.waypoints"
    f.write_text(text)
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(f))
    path = sample_path(result["segments"], 0.5)
    assert count == len(path)
    frame = uavplan.GeoFrame.parse(ORIGIN)
    home = loader.wp(0)
    assert (home.frame, home.command) == (0, 16) and home.z == pytest.approx(ORIGIN[2])
    for i in range(1, count):
        wp = loader.wp(i)
        assert (wp.command, wp.frame, wp.z) == (16, 3, pytest.approx(60.0))
        east, north, _ = frame.to_local(wp.x, wp.y)
        assert math.hypot(east - path[i].x, north - path[i].y) < 0.01


def test_the_f3548_volumes_parse_and_hold_the_path_in_space_and_time(mission: Any) -> None:
    _, result = mission
    volumes = json.loads(uavplan.export(result, "f3548", origin=ORIGIN, start_time=START))
    parsed = [ImplicitDict.parse(v, Volume4D) for v in volumes]
    assert sum(len(v.volume.outline_polygon.vertices) for v in parsed) <= 10_000
    shapes = []
    for v in parsed:
        vertices = [(p.lng, p.lat) for p in v.volume.outline_polygon.vertices]
        assert vertices[0] != vertices[-1], "F3548 outlines are not closed"
        assert v.volume.altitude_lower.reference == "W84" and v.volume.altitude_upper.units == "M"
        assert v.volume.altitude_lower.value < ORIGIN[2] + 50.0 < v.volume.altitude_upper.value
        shapes.append((v.time_start.value.datetime, v.time_end.value.datetime, Polygon(vertices)))
    frame = uavplan.GeoFrame.parse(ORIGIN)
    t0 = datetime(2026, 12, 17, 12, 0, tzinfo=UTC)
    for t, x, y in curve_samples(result["segments"]):
        lat, lon, _ = frame.to_geo(x, y)
        when = t0.timestamp() + t
        inside = [s for start, end, s in shapes if start.timestamp() - 1e-6 <= when <= end.timestamp() + 1e-6]
        assert any(s.contains(Point(lon, lat)) for s in inside), f"t = {t:.3f} s lies in no volume"


def test_f3548_needs_a_start_time(mission: Any) -> None:
    _, result = mission
    with pytest.raises(uavplan.GeoInputError) as e:
        uavplan.export(result, "f3548", origin=ORIGIN)
    assert e.value.field == "start_time"


def test_the_geojson_validates_with_times_per_vertex_and_the_no_fly_circles(mission: Any) -> None:
    scenario, result = mission
    statics = scenario["static_obstacles"]
    doc = json.loads(uavplan.export(result, "geojson", origin=ORIGIN, static_obstacles=statics))
    collection = FeatureCollection.model_validate(doc)
    line = collection.features[0]
    coords = doc["features"][0]["geometry"]["coordinates"]
    assert line.geometry is not None and line.geometry.type == "LineString"
    assert len(doc["features"][0]["properties"]["times"]) == len(coords)
    assert all(len(c) == 3 for c in coords)
    zones = doc["features"][1:]
    assert len(zones) == len(statics)
    frame = uavplan.GeoFrame.parse(ORIGIN)
    for zone, o in zip(zones, statics, strict=True):
        # the polygon drawn for a circle holds the whole circle
        ring = [frame.to_local(lat, lon)[:2] for lon, lat in zone["geometry"]["coordinates"][0]]
        assert Polygon(ring).buffer(1e-6).contains(Point(o["center"]).buffer(o["radius"], quad_segs=64))


ZONE = {"vertices": [[60.0, 10.0], [80.0, 10.0], [70.0, 25.0]]}


def test_the_qgc_plan_has_qgroundcontrol_field_names(mission: Any) -> None:
    scenario, result = mission
    statics = scenario["static_obstacles"]
    plan = json.loads(
        uavplan.export(result, "qgc-plan", origin=ORIGIN, static_obstacles=statics, no_fly_zones=[ZONE])
    )
    assert (plan["fileType"], plan["version"], plan["mission"]["version"]) == ("Plan", 1, 2)
    items = plan["mission"]["items"]
    assert len(items) == len(sample_path(result["segments"], 0.5)) - 1
    for k, item in enumerate(items):
        assert item["type"] == "SimpleItem" and item["command"] == 16 and item["doJumpId"] == k + 1
        assert len(item["params"]) == 7 and item["params"][1] == 5.0
    assert len(plan["mission"]["plannedHomePosition"]) == 3
    circles = plan["geoFence"]["circles"]
    assert len(circles) == len(scenario["static_obstacles"]) and not circles[0]["inclusion"]
    assert plan["mission"]["cruiseSpeed"] > 0
    (fence,) = plan["geoFence"]["polygons"]
    assert not fence["inclusion"] and len(fence["polygon"]) == 3
    frame = uavplan.GeoFrame.parse(ORIGIN)
    for (lat, lon), (x, y) in zip(fence["polygon"], ZONE["vertices"], strict=True):
        east, north, _ = frame.to_local(lat, lon)
        assert math.hypot(east - x, north - y) < 1e-3


def test_the_cli_exports_a_planned_result(mission: Any, tmp_path: Path, capsys: Any) -> None:
    _, result = mission
    f = tmp_path / "result.json"
    f.write_text(json.dumps(result))
    out = tmp_path / "mission.plan"
    assert (
        cli.main(["export", str(f), "--format", "qgc-plan", "--origin", "47.39,8.54", "--out", str(out)]) == 0
    )
    assert json.loads(out.read_text())["fileType"] == "Plan"
    code = cli.main(["export", str(f), "--format", "f3548", "--origin", "47.39,8.54"])
    assert code == cli.EXIT_INVALID
    assert "start_time" in capsys.readouterr().err
