"""Mission files in (issue 19): a QGroundControl ``.plan`` shaped as QGroundControl writes them
(nulls for unset params, camera and mount commands between the waypoints, a RETURN_TO_LAUNCH at
the end, a geoFence with exclusion and inclusion polygons and a circle), ``QGC WPL 110`` and
GeoJSON, each imported, planned, exported and imported again.

Every check is apart from the product: positions are projected by pyproj (not pymap3d), and
shapely judges the path against the fence."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import pytest
import uavplan
from pyproj import Transformer
from shapely.geometry import MultiPoint, Point, Polygon
from uavplan import cli
from uavplan.airspace import GeoInputError
from uavplan.airspace.document import localise

from bench.geographic import enu, passes_route, samples

PLAN = Path(__file__).parent / "data" / "qgc-survey-rtl.plan"


def load(path: Path) -> dict[str, Any]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return uavplan.load(path)


def fly(scenario: dict[str, Any]) -> tuple[dict[str, Any], Transformer]:
    result = localise(scenario).answer(uavplan.plan_mission(localise(scenario).scenario).to_dict())
    return result, enu(tuple(scenario["origin"]))


def local(t: Transformer, lat: float, lon: float) -> tuple[float, float]:
    e, n, _ = t.transform(lat, lon, 0.0)
    return e, n


def test_a_qgroundcontrol_plan_imports_with_its_skipped_commands_named() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario = uavplan.load(PLAN)
    skipped = [str(w.message) for w in caught]
    assert len(skipped) == 3 and all("not a navigation command" in m for m in skipped), skipped
    assert any("items[2]" in m and "206" in m for m in skipped)
    doc = json.loads(PLAN.read_text())
    assert scenario["origin"] == doc["mission"]["plannedHomePosition"]
    assert scenario["start"] == {"lat": 47.3970, "lon": 8.5456}  # the TAKEOFF's position
    assert [w["position"] for w in scenario["waypoints"]] == [
        {"lat": 47.3974, "lon": 8.5468},
        {"lat": 47.3982, "lon": 8.5470},
        {"lat": 47.3984, "lon": 8.5458},
    ]
    assert [w["radius"] for w in scenario["waypoints"]] == [5.0, 8.0, 5.0]  # param 2, or 5 m
    assert scenario["goal"] == {"lat": 47.3968, "lon": 8.5455}  # RTL: the planned home
    assert scenario["altitude"] == 50
    assert len(scenario["no_fly_zones"]["features"]) == 2
    assert scenario["static_obstacles"][0]["radius"] == 8.0


def test_the_imported_plan_flies_its_route_and_keeps_to_its_fence() -> None:
    scenario = load(PLAN)
    result, t = fly(scenario)
    assert result["status"] == "reached_goal", result["reason"]
    assert passes_route(scenario, result["segments"]), "a waypoint was missed, or passed out of order"
    fence = json.loads(PLAN.read_text())["geoFence"]
    exclusion, inclusion = (
        Polygon([local(t, lat, lon) for lat, lon in p["polygon"]]) for p in fence["polygons"]
    )
    everything = samples(result["segments"] + result["backup"])
    assert not everything.intersects(exclusion.buffer(-1e-6)), "the path enters the exclusion polygon"
    assert inclusion.buffer(1e-6).contains(everything), "the path leaves the keep-in boundary"
    centre = Point(local(t, *fence["circles"][0]["circle"]["center"]))
    assert everything.distance(centre) >= fence["circles"][0]["circle"]["radius"] - 1e-6


def test_plan_export_and_import_again_round_trip(tmp_path: Path) -> None:
    scenario = load(PLAN)
    result, _ = fly(scenario)
    exported = tmp_path / "again.plan"
    exported.write_text(
        uavplan.export(
            result,
            "qgc-plan",
            origin=scenario["origin"],
            static_obstacles=localise(scenario).scenario.get("static_obstacles", []),
            no_fly_zones=localise(scenario).scenario["no_fly_zones"],
        )
    )
    again = load(exported)
    # The exported waypoints are the flown path's vertices; flying them again keeps to the path.
    assert len(again["waypoints"]) > len(scenario["waypoints"])
    assert len(again["no_fly_zones"]["features"]) == len(localise(scenario).scenario["no_fly_zones"])
    result2, t = fly(again)
    assert result2["status"] == "reached_goal", result2["reason"]
    first = MultiPoint([local(t, lat, lon) for lat, lon, _, _ in result["geo"]["path"]])
    second = samples(result2["segments"])
    assert second.hausdorff_distance(first) < 10.0


def test_an_exported_wpl_and_geojson_import_again(tmp_path: Path) -> None:
    scenario = load(PLAN)
    result, t = fly(scenario)
    zones = localise(scenario).scenario["no_fly_zones"]
    wpl = tmp_path / "route.waypoints"
    wpl.write_text(uavplan.export(result, "wpl", origin=scenario["origin"]))
    route = load(wpl)
    rows = wpl.read_text().splitlines()[2:]
    assert len(route["waypoints"]) + 1 == len(rows)  # the last row is the goal
    lat, lon = (float(v) for v in rows[-1].split("\t")[8:10])
    assert route["goal"] == {"lat": pytest.approx(lat), "lon": pytest.approx(lon)}
    gj = tmp_path / "mission.geojson"
    gj.write_text(uavplan.export(result, "geojson", origin=scenario["origin"], no_fly_zones=zones))
    mission = load(gj)
    start = result["geo"]["path"][0]
    assert (mission["start"]["lat"], mission["start"]["lon"]) == pytest.approx((start[0], start[1]))
    assert len(mission["no_fly_zones"]["features"]) == len(zones)
    again, _ = fly(mission)
    assert again["status"] == "reached_goal", again["reason"]


def test_the_cli_plans_a_plan_file_and_exports_it_with_its_fence(tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "result.json"
    assert cli.main(["plan", str(PLAN), "--out", str(out)]) == 0
    assert "skipped MAV_CMD 205" in capsys.readouterr().err
    exported = tmp_path / "out.plan"
    assert (
        cli.main(
            ["export", "--format", "qgc-plan", "--scenario", str(PLAN), str(out), "--out", str(exported)]
        )
        == 0
    )
    fence = json.loads(exported.read_text())["geoFence"]
    assert fence["circles"] and fence["polygons"]


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda d: d["mission"].pop("plannedHomePosition"), "mission.plannedHomePosition"),
        (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, "north"), "mission.items[1].params[4]"),
        (lambda d: d["mission"]["items"][1].__setitem__("params", [0, 0]), "mission.items[1].params"),
        (
            lambda d: d["geoFence"]["circles"][0]["circle"].__setitem__("radius", -1),
            "geoFence.circles[0].circle",
        ),
        (
            lambda d: d["mission"]["plannedHomePosition"].__setitem__(0, 123.0),
            "mission.plannedHomePosition.lat",
        ),
    ],
)
def test_a_bad_plan_file_is_refused_naming_the_field(change: Any, field: str, tmp_path: Path) -> None:
    doc = json.loads(PLAN.read_text())
    change(doc)
    bad = tmp_path / "bad.plan"
    bad.write_text(json.dumps(doc))
    with pytest.raises(GeoInputError) as e:
        uavplan.load(bad)
    assert e.value.field == field, e.value.field


def test_export_takes_what_it_needs_from_the_scenario_or_the_answer() -> None:
    scenario = load(PLAN)
    result, t = fly(scenario)  # an answer with its geo block
    from_answer = json.loads(uavplan.export(result, "geojson"))
    planned = uavplan.plan_mission(localise(scenario).scenario)  # a MissionResult, local only
    from_scenario = json.loads(uavplan.export(planned, "qgc-plan", scenario=scenario))
    home = from_scenario["mission"]["plannedHomePosition"]
    assert (home[0], home[1]) == pytest.approx((47.3970, 8.5456), abs=1e-9)  # the TAKEOFF's position
    fence = from_scenario["geoFence"]
    assert fence["circles"] and len(fence["polygons"]) == len(localise(scenario).scenario["no_fly_zones"])
    lon, lat, _ = from_answer["features"][0]["geometry"]["coordinates"][0]
    assert (lat, lon) == pytest.approx(tuple(result["geo"]["path"][0][:2]))
    with pytest.raises(GeoInputError) as e:
        uavplan.export(planned, "wpl")
    assert e.value.field == "origin"
