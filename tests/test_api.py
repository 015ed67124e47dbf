"""The HTTP service: plans checked by the independent verifier, missions, every
validation error, auth, deadlines, the body cap, metrics, and one real uvicorn."""

from __future__ import annotations

import copy
import itertools
import json
import math
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import numpy as np
import pytest
import uavplan
from conftest import verify_window, wait_until_healthy
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from uavplan import scenarios
from uavplan.service import app as app_module
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.load import mid_mission_windows, stop_server
from bench.tangent_graph import shortest_path
from bench.verifier import arc_length, bezier_eval, default_field_of_view, verify_mission, verify_path

PAPER = scenarios.paper_random(1)


def ring(radius: float) -> list[dict[str, Any]]:
    """A closed ring of 40 circles of radius 3 around the start."""
    return [
        {
            "center": [radius * math.cos(2 * math.pi * k / 40), radius * math.sin(2 * math.pi * k / 40)],
            "radius": 3.0,
        }
        for k in range(40)
    ]


# 7 m from the start to the circles' edges: no segment of at least 10 m within the 5 m turn radius fits, so no
# plan exists. (In a ring of radius 20 the aircraft can circle: see the mission test below.)
RING = ring(10.0)


def window_request(doc: dict[str, Any] = PAPER, **extra: Any) -> dict[str, Any]:
    return {
        "state": {"position": doc["start"], "time": 0.0},
        "goal": doc["goal"],
        "static_obstacles": doc["static_obstacles"],
        "dynamic_obstacles": doc["dynamic_obstacles"],
        **extra,
    }


@pytest.fixture(autouse=True, scope="module")
def _hermetic_settings() -> Iterator[None]:
    """A developer's UAVPLAN_* variables must not change what these tests see."""
    with pytest.MonkeyPatch.context() as mp:
        for name in list(os.environ):
            if name.startswith("UAVPLAN_"):
                mp.delenv(name)
        yield


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(api_key=None))) as c:
        yield c


def assert_error(resp: httpx.Response, status: int, field: str | None, reason_part: str = "") -> dict:
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith("application/json")
    body = resp.json()
    items = body["detail"]
    assert items and all(isinstance(i["reason"], str) and i["reason"] for i in items), body
    if field is not None:
        match = [i for i in items if i["field"] == field or str(i["field"]).startswith(field + ".")]
        assert match, f"no error names {field!r}: {body}"
        assert any(reason_part in i["reason"] for i in match), body
    return body


# --- health, docs ---------------------------------------------------------------


def test_health_and_readiness(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    r = client.get("/readyz")
    assert r.status_code == 200 and r.json()["status"] == "ready"


def test_openapi_has_paper_examples_and_error_schema(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    plan = spec["paths"]["/plan"]["post"]
    examples = plan["requestBody"]["content"]["application/json"]["examples"]
    assert "paper_random" in examples and examples["paper_random"]["value"]["static_obstacles"]
    missions = spec["paths"]["/missions"]["post"]["requestBody"]["content"]["application/json"]["examples"]
    assert missions["figure9"]["value"]["name"] == "figure9-paper"
    assert plan["responses"]["422"]["content"]["application/json"]["schema"]["$ref"].endswith("ErrorResponse")
    assert client.get("/docs").status_code == 200


def test_examples_in_the_docs_are_accepted(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    for path in ("/plan", "/missions"):
        examples = spec["paths"][path]["post"]["requestBody"]["content"]["application/json"]["examples"]
        for name, ex in examples.items():
            r = client.post(path, json=ex["value"])
            assert r.status_code == 200, (path, name, r.text)


# --- valid plans ----------------------------------------------------------------


@pytest.mark.parametrize("objective", ["length", "time", "energy"])
def test_plan_each_objective_is_verified_safe(client: TestClient, objective: str) -> None:
    req = window_request(objective=objective)
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] in ("ok", "deadline")
    assert doc["commit"] == 1 and len(doc["segments"]) == uavplan.defaults()["segments_per_window"]
    assert set(doc["stats"]) >= {"scp_iterations", "starts_tried", "starts_feasible", "solve_time_ms"}
    # Time inside the convex solver is part of the window's wall time, and never nothing.
    assert 0 < doc["stats"]["solver_time_ms"] <= doc["stats"]["solve_time_ms"]
    assert doc["stats"]["solves"] >= doc["stats"]["starts_tried"] >= 1
    assert doc["min_clearance"] >= 0
    for seg in doc["segments"]:
        assert set(seg) >= {
            "control_points",
            "start_time",
            "end_time",
            "length",
            "speed",
            "min_speed",
            "max_speed",
        }
        assert len(seg["control_points"]) == 3
        assert seg["min_speed"] <= seg["speed"] <= seg["max_speed"]
    report = verify_window(doc, req)
    assert report.ok, report.violations
    assert report.min_clearance >= 0


def test_plan_with_moving_obstacles_and_custom_limits(client: TestClient) -> None:
    fig = scenarios.figure10("paper", "energy")
    limits = {"segment_time": 1.0, "min_length": 9.0, "max_length": 14.0, "min_turn_radius": 6.0}
    req = window_request(fig, objective="energy", limits=limits, segments=4)
    doc = client.post("/plan", json=req).json()
    assert len(doc["segments"]) == 4
    report = verify_window(doc, req)
    assert report.ok, report.violations


def test_mid_flight_window_with_warm_start_continues_the_plan(client: TestClient) -> None:
    req = window_request()
    first = client.post("/plan", json=req).json()
    p = first["segments"][0]["control_points"]
    dt = first["segments"][0]["end_time"] - first["segments"][0]["start_time"]
    velocity = [2 * (p[2][0] - p[1][0]) / dt, 2 * (p[2][1] - p[1][1]) / dt]
    nxt = window_request(
        state={"position": p[2], "velocity": velocity, "time": first["segments"][0]["end_time"]},
        warm_start=first["segments"][1:],
    )
    r = client.post("/plan", json=nxt)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["segments"][0]["start_time"] == pytest.approx(1.0)
    report = verify_window(doc, nxt, check_start_time=False)
    assert report.ok, report.violations  # includes start point and start velocity


def test_samples_are_time_parameterised(client: TestClient) -> None:
    req = window_request(samples_hz=10)
    doc = client.post("/plan", json=req).json()
    samples = doc["samples"]
    horizon = doc["segments"][-1]["end_time"] - doc["segments"][0]["start_time"]
    assert len(samples) == round(10 * horizon) + 1
    ts = [s["t"] for s in samples]
    assert ts == sorted(ts) and ts[0] == 0.0 and ts[-1] == pytest.approx(horizon)
    assert samples[0]["position"] == pytest.approx(req["state"]["position"])
    assert samples[-1]["position"] == pytest.approx(doc["segments"][-1]["control_points"][2])
    for s in samples:
        v = s["velocity"]
        assert s["heading"] == pytest.approx(math.atan2(v[1], v[0]))
    assert "samples" not in client.post("/plan", json=window_request()).json()


def test_extreme_but_valid_times_answer_finite_json(client: TestClient) -> None:
    # Short segments late in a long mission: start and end times must stay distinct.
    req = {"state": {"position": [0, 0], "time": 1e6}, "goal": [100, 100], "samples_hz": 0.001}
    req["limits"] = {"segment_time": 1e-3, "min_length": 1e-3, "max_length": 2e-3, "min_turn_radius": 0}
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert all(s["end_time"] > s["start_time"] for s in doc["segments"])
    assert all(math.isfinite(v) for s in doc["samples"] for v in (s["t"], *s["position"], *s["velocity"]))


def test_non_finite_numbers_in_an_answer_become_null(monkeypatch: pytest.MonkeyPatch) -> None:
    doc = uavplan.plan_window({"position": [0.0, 0.0]}, [100.0, 100.0]).to_dict()
    doc["objective_value"] = float("inf")
    doc["segments"][0]["speed"] = float("nan")

    class Answer:  # a window answer whose document holds non-finite numbers
        def to_dict(self) -> dict:
            return doc

    monkeypatch.setattr(uavplan, "plan_window", lambda **_: Answer())
    with TestClient(create_app(Settings())) as c:
        r = c.post("/plan", json={"state": {"position": [0, 0]}, "goal": [100, 100]})
    assert r.status_code == 200, r.text
    assert r.json()["objective_value"] is None and r.json()["segments"][0]["speed"] is None


def test_no_obstacles_gives_null_clearance_not_an_error(client: TestClient) -> None:
    r = client.post("/plan", json={"state": {"position": [0, 0]}, "goal": [100, 100]})
    assert r.status_code == 200 and r.json()["min_clearance"] is None


def test_infeasible_window_is_200_with_reason(client: TestClient) -> None:
    # Deciding infeasibility tries every start (72 here); the default 1 s budget ran out first on a
    # loaded 2-core machine (a 422 naming the budget, not this answer), so the budget is made roomy.
    r = client.post(
        "/plan",
        json={
            "state": {"position": [0, 0]},
            "goal": [100, 100],
            "static_obstacles": RING,
            "time_budget_ms": 10000,
        },
    )
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "infeasible" and doc["segments"] == [] and doc["commit"] == 0
    assert doc["tail"] == []
    assert "obstacles" in doc["reason"]


# --- missions -------------------------------------------------------------------


@pytest.mark.parametrize(
    "scenario",
    [
        scenarios.figure9("paper"),
        scenarios.figure9("code"),
        scenarios.figure10("paper"),
        scenarios.figure10("code"),
    ],
    ids=lambda s: s["name"],
)
def test_paper_moving_obstacle_missions_reach_the_goal(client: TestClient, scenario: dict) -> None:
    r = client.post("/missions", json=scenario)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "reached_goal" and doc["reached_goal"] and doc["mode"] == "receding_horizon"
    assert doc["windows"] and doc["metrics"]["segments"] == len(doc["segments"])
    report = verify_mission(doc, scenario)
    assert report.ok, report.violations


def test_full_knowledge_mission(client: TestClient) -> None:
    scenario = scenarios.figure10("paper")
    r = client.post("/missions", json={**scenario, "mode": "full_knowledge"})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["mode"] == "full_knowledge" and doc["reached_goal"]
    assert verify_mission(doc, scenario).ok


def test_mission_without_a_way_out_reports_no_safe_plan(client: TestClient) -> None:
    r = client.post("/missions", json={"static_obstacles": RING})
    assert r.status_code == 200
    doc = r.json()
    assert doc["status"] == "no_safe_plan" and not doc["reached_goal"] and doc["reason"]
    # It never planned: nothing was flown, and nothing is left to fly.
    assert doc["segments"] == [] and doc["backup"] == [] and doc["backup_lap"] == 0
    # The failed window reports the search it spent and what it saw.
    (failed,) = doc["windows"]
    assert failed["outcome"] == "failed" and failed["reason"]
    assert failed["solves"] > 0 and failed["scp_iterations"] > 0
    assert failed["starts_tried"] >= 3 and failed["obstacles_in_view"] == len(RING)


def test_mission_in_a_ring_it_can_circle_in_holds_safely_and_ends_holding(client: TestClient) -> None:
    # 17 m to the circles' edges: room to circle but no way out. The mission circles, every committed
    # segment is clear, and it ends holding on its verified backup with the stall's reason, not a loop
    # or a failure.
    wide = ring(20.0)
    r = client.post("/missions", json={"static_obstacles": wide})
    assert r.status_code == 200
    doc = r.json()
    assert doc["status"] == "holding" and not doc["reached_goal"] and "no progress" in doc["reason"]
    assert len(doc["segments"]) > 10
    report = verify_mission(doc, {"static_obstacles": wide}, check_goal=False, check_speeds=True)
    assert report.ok, report.violations
    # What it is left to fly, after what it flew, is as clear: a closed lap inside the ring.
    assert doc["backup_lap"] >= 3 and len(doc["backup"]) >= doc["backup_lap"]
    both = {"segments": doc["segments"] + doc["backup"]}
    report = verify_mission(both, {"static_obstacles": wide}, check_goal=False, check_speeds=True)
    assert report.ok, report.violations
    lap = doc["backup"][-doc["backup_lap"] :]
    assert lap[-1]["control_points"][2] == pytest.approx(lap[0]["control_points"][0], abs=1e-6)


def _check_samples_on_segments(
    samples: list[dict[str, Any]], segments: list[dict[str, Any]], hz: float
) -> None:
    """Samples against the segments' control points, evaluated here with the verifier's Bézier code."""
    t_start, t_end = segments[0]["start_time"], segments[-1]["end_time"]
    assert len(samples) == round((t_end - t_start) * hz) + 1
    ts = np.array([s["t"] for s in samples])
    assert np.all(np.diff(ts) > 0) and ts[0] == pytest.approx(t_start) and ts[-1] == pytest.approx(t_end)
    assert np.diff(ts) == pytest.approx(np.full(len(ts) - 1, 1 / hz))
    starts = np.array([s["start_time"] for s in segments])
    for smp in samples:
        i = min(int(np.searchsorted(starts, smp["t"] + 1e-9, side="right")) - 1, len(segments) - 1)
        seg = segments[i]
        dur = seg["end_time"] - seg["start_time"]
        u = (smp["t"] - seg["start_time"]) / dur
        assert -1e-9 <= u <= 1 + 1e-9
        cp = np.asarray(seg["control_points"], float)
        assert smp["position"] == pytest.approx(bezier_eval(cp, [u])[0, 0], abs=1e-9)
        vel = (2 * (1 - u) * (cp[1] - cp[0]) + 2 * u * (cp[2] - cp[1])) / dur
        assert smp["velocity"] == pytest.approx(vel, abs=1e-9)
        v = smp["velocity"]
        assert math.hypot(*v) > 0 and smp["heading"] == pytest.approx(math.atan2(v[1], v[0]), abs=1e-12)
        unit = np.array([math.cos(smp["heading"]), math.sin(smp["heading"])])
        assert unit @ np.asarray(v) == pytest.approx(math.hypot(*v))  # heading points along v


@pytest.mark.parametrize("mode", ["receding_horizon", "full_knowledge"])
def test_mission_samples_cover_the_committed_path(client: TestClient, mode: str) -> None:
    scenario = scenarios.figure10("paper")
    r = client.post("/missions", json={**scenario, "mode": mode, "samples_hz": 10})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["reached_goal"] and doc["segments"]
    _check_samples_on_segments(doc["samples"], doc["segments"], 10)
    assert doc["samples"][0]["position"] == pytest.approx(scenario["start"])
    assert doc["samples"][-1]["position"] == pytest.approx(scenario["goal"], abs=1e-6)
    # The same mission without samples_hz has no samples and the same segments.
    plain = client.post("/missions", json={**scenario, "mode": mode}).json()
    assert "samples" not in plain and plain["segments"] == doc["segments"]


def test_mission_samples_match_the_python_module(client: TestClient) -> None:
    scenario = scenarios.figure9("paper")
    doc = client.post("/missions", json={**scenario, "samples_hz": 4}).json()
    _check_samples_on_segments(doc["samples"], doc["segments"], 4)
    res = uavplan.plan_mission(scenario)  # the module call gives the same rows
    rows = res.sample(4)
    assert res.sample_count(4) == len(rows) == len(doc["samples"])
    assert rows[:, 0] == pytest.approx([s["t"] for s in doc["samples"]])
    assert rows[:, 1:3] == pytest.approx(np.array([s["position"] for s in doc["samples"]]))


def test_infeasible_mission_with_samples_has_none(client: TestClient) -> None:
    r = client.post("/missions", json={"static_obstacles": RING, "samples_hz": 10})
    assert r.status_code == 200 and r.json()["status"] == "no_safe_plan"
    assert r.json()["samples"] == []


def test_mission_sample_cap_is_422_before_planning(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    def never(*_: Any, **__: Any) -> None:
        raise AssertionError("planned although the sample cap was already exceeded")

    monkeypatch.setattr(uavplan, "plan_mission", never)
    far = {"start": [0, 0], "goal": [100_000, 0], "samples_hz": 1000}  # >= 6667 segments x 1000 + 1
    assert_error(client.post("/missions", json=far), 422, "samples_hz", "more than 100000")
    slow = {**scenarios.figure9("paper"), "limits": {"segment_time": 200.0}, "samples_hz": 1000}
    assert_error(client.post("/missions", json=slow), 422, "samples_hz", "samples")


def test_mission_sample_cap_counts_the_planned_path(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    from uavplan.service import schemas

    scenario = scenarios.figure10("paper")
    hz = 9
    n_segments = len(client.post("/missions", json=scenario).json()["segments"])
    k_min = math.ceil(math.dist(scenario["start"], scenario["goal"]) / scenario["limits"]["max_length"])
    assert n_segments > k_min  # the path is longer than the straight line's segment count
    cap = n_segments * hz  # one fewer than the mission gives, more than the straight line would
    assert k_min * hz + 1 <= cap
    monkeypatch.setattr(schemas, "MAX_SAMPLES", cap)
    r = client.post("/missions", json={**scenario, "samples_hz": hz})
    assert_error(r, 422, "samples_hz", f"would give {cap + 1} samples")
    monkeypatch.setattr(schemas, "MAX_SAMPLES", cap + 1)  # exactly at the cap: accepted
    r = client.post("/missions", json={**scenario, "samples_hz": hz})
    assert r.status_code == 200 and len(r.json()["samples"]) == cap + 1


def test_sample_cap_in_python_is_a_value_error() -> None:
    res = uavplan.plan_mission(scenarios.figure10("paper"))
    n = res.sample_count(10)
    assert len(res.sample(10, max_samples=n)) == n
    with pytest.raises(ValueError, match="samples") as exc:
        res.sample(10, max_samples=n - 1)
    assert isinstance(exc.value, uavplan.InvalidInputError) and exc.value.field == "samples_hz"
    with pytest.raises(uavplan.InvalidInputError):
        res.sample(0)


# --- validation -----------------------------------------------------------------


def _set(doc: dict, path: str, value: Any) -> dict:
    doc = copy.deepcopy(doc)
    keys = path.split(".")
    cur: Any = doc
    for k in keys[:-1]:
        cur = cur[int(k)] if isinstance(cur, list) else cur[k]
    last = keys[-1]
    if isinstance(cur, list):
        cur[int(last)] = value
    elif value is _DELETE:
        del cur[last]
    else:
        cur[last] = value
    return doc


_DELETE = object()
BASE = window_request(dynamic_obstacles=[{"center": [60.0, 10.0], "radius": 3.0, "velocity": [0.0, 1.0]}])

PLAN_CASES = [
    ("static_obstacles.0.radius", 0, "static_obstacles.0.radius"),
    ("static_obstacles.0.radius", -2.5, "static_obstacles.0.radius"),
    ("static_obstacles.0.radius", "big", "static_obstacles.0.radius"),
    ("static_obstacles.0.center", [1.0], "static_obstacles.0.center"),
    ("static_obstacles.0.center", [1.0, 2.0, 3.0], "static_obstacles.0.center"),
    ("static_obstacles.0.center", [2e6, 0.0], "static_obstacles.0.center.0"),
    ("static_obstacles.0.colour", "red", "static_obstacles.0.colour"),
    ("dynamic_obstacles.0.velocity", _DELETE, "dynamic_obstacles.0.velocity"),
    ("dynamic_obstacles.0.radius", 0.0, "dynamic_obstacles.0.radius"),
    ("goal", [0.0, -1e7], "goal.1"),
    ("goal", _DELETE, "goal"),
    ("goal", None, "goal"),
    ("state", _DELETE, "state"),
    ("state.position", "here", "state.position"),
    ("state.velocity", [0.0, 0.0], "state.velocity"),
    ("state.time", "noon", "state.time"),
    ("objective", "speed", "objective"),
    ("segments", 0, "segments"),
    ("segments", 9, "segments"),
    ("segments", 2.5, "segments"),
    ("limits", {"min_length": 15.0, "max_length": 10.0}, "limits.max_length"),
    ("limits", {"min_length": 20.0}, "limits.max_length"),
    ("limits", {"segment_time": 0.0}, "limits.segment_time"),
    ("limits", {"segment_time": 1e-12}, "limits.segment_time"),
    ("limits", {"min_turn_radius": -1.0}, "limits.min_turn_radius"),
    ("limits", {"wingspan": 3.0}, "limits.wingspan"),
    ("field_of_view", 0.0, "field_of_view"),
    ("aircraft", {"oswald_efficiency": 1.5}, "aircraft.oswald_efficiency"),
    ("aircraft", {"weight": -1.0}, "aircraft.weight"),
    ("safety_margin", -0.1, "safety_margin"),
    ("backup", "yes", "backup"),
    ("hold_horizon", 0.0, "hold_horizon"),
    ("hold_horizon", 120.5, "hold_horizon"),
    ("warm_start", [{"control_points": [[0, 0], [1, 1]]}], "warm_start.0.control_points"),
    ("warm_start_backup", [{"control_points": [[0, 0], [1, 1]]}], "warm_start_backup.0.control_points"),
    # segments[1:] and a tail fit (at most max_segments - 1 + max_viability_tail); one more is too many
    (
        "warm_start",
        [{"control_points": [[0, 0], [1, 1], [2, 2]]}]
        * (uavplan.defaults()["max_segments_per_window"] + uavplan.defaults()["max_viability_tail"] + 1),
        "warm_start",
    ),
    ("time_budget_ms", 0, "time_budget_ms"),
    ("time_budget_ms", -5, "time_budget_ms"),
    ("samples_hz", 0, "samples_hz"),
    ("samples_hz", 5000, "samples_hz"),
    ("bogus", 1, "bogus"),
]


@pytest.mark.parametrize(
    ("path", "value", "field"), PLAN_CASES, ids=[f"{c[0]}={c[1]!r}"[:60] for c in PLAN_CASES]
)
def test_plan_validation_errors_name_the_field(client: TestClient, path: str, value: Any, field: str) -> None:
    assert_error(client.post("/plan", json=_set(BASE, path, value)), 422, field)


@pytest.mark.parametrize(
    ("raw", "field"),
    [
        ('{"state": {"position": [0, 0]}, "goal": [NaN, 1]}', "goal.0"),
        ('{"state": {"position": [0, Infinity]}, "goal": [1, 1]}', "state.position.1"),
        ('{"state": {"position": [0, 0]}, "goal": [1, 1e400]}', "goal.1"),
        (
            '{"state": {"position": [0, 0]}, "goal": [1, 1], '
            '"static_obstacles": [{"center": [5, 5], "radius": NaN}]}',
            "static_obstacles.0.radius",
        ),
        ('{"state": {"position": [0, 0], "velocity": [-Infinity, 1]}, "goal": [1, 1]}', "state.velocity.0"),
        ('{"state": {"position": [0, 0]}, "goal": [1, 1], "time_budget_ms": NaN}', "time_budget_ms"),
        ('{"state": ', "body"),
        ("[1, 2]", "body"),
        ('"plan"', "body"),
        ("", "body"),
    ],
)
def test_non_finite_and_malformed_json_is_422(client: TestClient, raw: str, field: str) -> None:
    r = client.post("/plan", content=raw, headers={"content-type": "application/json"})
    assert_error(r, 422, field)


def test_start_inside_an_obstacle_names_its_index(client: TestClient) -> None:
    obstacles = [{"center": [50.0 + 10 * k, 0.0], "radius": 2.0} for k in range(3)]
    obstacles.append({"center": [10.0, 10.0], "radius": 3.0})
    req = {"state": {"position": [11.0, 10.0]}, "goal": [100, 100], "static_obstacles": obstacles}
    assert_error(client.post("/plan", json=req), 422, "state.position", "static_obstacles[3]")
    req = {"state": {"position": [0.0, 0.0]}, "goal": [10.5, 9.5], "static_obstacles": obstacles}
    assert_error(client.post("/plan", json=req), 422, "goal", "static_obstacles[3]")
    mission = {"start": [10.0, 11.0], "static_obstacles": obstacles}
    assert_error(client.post("/missions", json=mission), 422, "start", "static_obstacles[3]")
    mission = {"goal": [51.0, 0.5], "static_obstacles": obstacles}
    assert_error(client.post("/missions", json=mission), 422, "goal", "static_obstacles[0]")


MISSION_CASES = [
    ({"mode": "teleport"}, "mode"),
    ({"segments_per_window": 9}, "segments_per_window"),
    ({"limits": {"min_length": 30.0}}, "limits.max_length"),
    ({"start_velocity": [0.0, 0.0]}, "start_velocity"),
    ({"max_steps": 0}, "max_steps"),
    ({"backup": 0}, "backup"),
    ({"hold_horizon": -1.0}, "hold_horizon"),
    ({"static_obstacles": [{"center": [5, 5], "radius": 0}]}, "static_obstacles.0.radius"),
    ({"dynamic_obstacles": [{"center": [5, 5], "radius": 1}]}, "dynamic_obstacles.0.velocity"),
    ({"start": [1e7, 0]}, "start.0"),
    ({"name": "x" * 500}, "name"),
    ({"objective": "fuel"}, "objective"),
    ({"time_budget_ms": -1}, "time_budget_ms"),
    ({"samples_hz": 0}, "samples_hz"),
    ({"samples_hz": 5000}, "samples_hz"),
    ({"samples_hz": "fast"}, "samples_hz"),
    ({"wind": [1, 2]}, "wind"),
]


@pytest.mark.parametrize(("patch", "field"), MISSION_CASES, ids=[c[1] for c in MISSION_CASES])
def test_mission_validation_errors_name_the_field(client: TestClient, patch: dict, field: str) -> None:
    assert_error(client.post("/missions", json={**scenarios.figure9("paper"), **patch}), 422, field)


def test_obstacle_count_cap() -> None:
    with TestClient(create_app(Settings(max_obstacles=10))) as c:
        req = window_request()  # 40-60 obstacles
        assert_error(c.post("/plan", json=req), 422, "static_obstacles", "at most 10")
        assert_error(c.post("/missions", json=PAPER), 422, "static_obstacles", "at most 10")
        ok = window_request(static_obstacles=PAPER["static_obstacles"][:10])
        assert c.post("/plan", json=ok).status_code == 200


# --- errors outside validation ----------------------------------------------------


def test_unknown_route_and_method_are_json(client: TestClient) -> None:
    assert_error(client.get("/nowhere"), 404, "path")
    assert_error(client.get("/plan"), 405, "method")


def test_unexpected_exception_is_a_500_without_trace(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*_: Any, **__: Any) -> None:
        raise RuntimeError("secret internals /home/x.py line 3")

    monkeypatch.setattr(uavplan, "plan_window", boom)
    with TestClient(create_app(Settings()), raise_server_exceptions=False) as c:
        r = c.post("/plan", json=window_request())
    body = assert_error(r, 500, None)
    assert "secret" not in r.text and "Traceback" not in r.text
    assert body["detail"][0]["reason"] == "internal server error"


# --- auth, CORS --------------------------------------------------------------------


def test_api_key_required_when_set() -> None:
    with TestClient(create_app(Settings(api_key="s3cret"))) as c:
        assert_error(c.post("/plan", json=window_request()), 401, "X-API-Key")
        assert_error(c.post("/plan", json=window_request(), headers={"X-API-Key": "wrong"}), 401, "X-API-Key")
        assert_error(c.post("/missions", json=scenarios.figure9()), 401, "X-API-Key")
        assert_error(c.get("/metrics"), 401, "X-API-Key")
        assert c.post("/plan", json=window_request(), headers={"X-API-Key": "s3cret"}).status_code == 200
        assert c.get("/metrics", headers={"X-API-Key": "s3cret"}).status_code == 200
        assert c.get("/healthz").status_code == 200
        assert c.get("/readyz").status_code == 200
        assert c.get("/openapi.json").status_code == 200


def test_no_key_needed_when_unset(client: TestClient) -> None:
    assert client.post("/plan", json=window_request(), headers={"X-API-Key": "anything"}).status_code == 200


def test_cors_off_unless_configured(client: TestClient) -> None:
    preflight = {"Origin": "https://ops.example", "Access-Control-Request-Method": "POST"}
    r = client.options("/plan", headers=preflight)
    assert "access-control-allow-origin" not in r.headers
    with TestClient(create_app(Settings(cors_origins="https://ops.example"))) as c:
        r = c.options("/plan", headers=preflight)
        assert r.headers["access-control-allow-origin"] == "https://ops.example"
        r = c.options("/plan", headers={**preflight, "Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in r.headers


# --- deadlines ------------------------------------------------------------------


def test_budget_too_small_to_plan_is_a_422_naming_it(client: TestClient) -> None:
    # Issue 20 #8: the client's budget was too small; a 5xx would invite proxies to retry it.
    req = {"state": {"position": [0, 0]}, "goal": [100, 100], "static_obstacles": RING, "time_budget_ms": 1}
    body = assert_error(client.post("/plan", json=req), 422, "time_budget_ms", "too small to plan")
    assert "time budget" in body["detail"][0]["reason"]


def test_server_caps_the_requested_budget() -> None:
    # Unbudgeted, the ring is proven infeasible (200); a 2 ms cap cuts it short (422).
    req = {
        "state": {"position": [0, 0]},
        "goal": [100, 100],
        "static_obstacles": RING,
        "time_budget_ms": 600_000,
    }
    with TestClient(create_app(Settings(max_time_budget_ms=2))) as c:
        assert_error(c.post("/plan", json=req), 422, "time_budget_ms", "2 ms is too small")
    req.pop("time_budget_ms")
    with TestClient(create_app(Settings(default_time_budget_ms=2))) as c:
        assert_error(c.post("/plan", json=req), 422, "time_budget_ms", "2 ms is too small")


def test_a_map_too_large_to_route_in_the_budget_plans_by_the_straight_line_and_says_so(
    client: TestClient,
) -> None:
    # 4,000 circles far from the flight: their tangent graph takes seconds to build, the budget is
    # 300 ms. The answer is a verified plan scored by the straight line, with a warning naming why.
    far = [
        {"center": [300 + 900 * ((i * 0.618034) % 1), 300 + 900 * ((i * 0.754878) % 1)], "radius": 3.0}
        for i in range(4000)
    ]
    req = {
        "state": {"position": [0, 0], "velocity": [9, 9]},
        "goal": [100, 100],
        "static_obstacles": far,
        "time_budget_ms": 300,
    }
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] in ("ok", "deadline")
    assert body["guidance"] == "paper"
    assert any(w.startswith("guidance:") and "4000 static obstacles" in w for w in body["warnings"])
    report = verify_path(
        [s["control_points"] for s in body["segments"]],
        static_obstacles=far,
        start=[0, 0],
        goal=None,
        check_goal=False,
    )
    assert report.ok, report.violations
    # A small map is routed as asked, with nothing to report.
    small = client.post("/plan", json={**req, "static_obstacles": far[:40]}).json()
    assert small["guidance"] == "shortest_path" and small["warnings"] == []


def test_mission_deadline_returns_the_partial_mission(client: TestClient) -> None:
    r = client.post("/missions", json={**scenarios.dense(3), "time_budget_ms": 1})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "deadline" and not doc["reached_goal"] and "time budget" in doc["reason"]


def test_a_planner_that_never_answers_is_abandoned(monkeypatch: pytest.MonkeyPatch) -> None:
    def stuck(*_: Any, **__: Any) -> None:
        time.sleep(1.5)

    monkeypatch.setattr(uavplan, "plan_window", stuck)
    monkeypatch.setattr(app_module, "GUARD_SLACK_S", 0.1)
    with TestClient(create_app(Settings())) as c:
        r = c.post("/plan", json={**window_request(), "time_budget_ms": 1})
        assert_error(r, 503, "time_budget_ms", "did not answer")
        metrics = c.get("/metrics").text
    assert 'uavplan_planner_solve_seconds_count{kind="window",outcome="abandoned"} 1.0' in metrics


# --- body cap -------------------------------------------------------------------


def test_body_size_cap_is_413() -> None:
    with TestClient(create_app(Settings(max_body_bytes=2000))) as c:
        big = window_request()  # ~3 kB of obstacles
        assert len(json.dumps(big)) > 2000
        assert_error(c.post("/plan", json=big), 413, "body")

        def chunks() -> Iterator[bytes]:  # no Content-Length: counted while streaming
            data = json.dumps(big).encode()
            for i in range(0, len(data), 500):
                yield data[i : i + 500]

        r = c.post("/plan", content=chunks(), headers={"content-type": "application/json"})
        assert_error(r, 413, "body")
        small = window_request(static_obstacles=PAPER["static_obstacles"][:5])
        assert c.post("/plan", json=small).status_code == 200


# --- metrics --------------------------------------------------------------------


def test_metrics_count_requests_by_route_and_status() -> None:
    with TestClient(create_app(Settings())) as c:
        for _ in range(2):
            assert c.post("/plan", json=window_request()).status_code == 200
        assert c.post("/plan", json={"goal": [1, 1]}).status_code == 422
        c.get("/nowhere")
        r = c.get("/metrics")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    text = r.text
    assert 'uavplan_http_requests_total{route="/plan",method="POST",status="200"} 2.0' in text
    assert 'uavplan_http_requests_total{route="/plan",method="POST",status="422"} 1.0' in text
    assert 'uavplan_http_requests_total{route="other",method="GET",status="404"} 1.0' in text
    assert "# TYPE uavplan_http_request_duration_seconds histogram" in text
    assert (
        'uavplan_http_request_duration_seconds_bucket{route="/plan",method="POST",status="200",le="+Inf"} 2.0'
        in text
    )
    assert 'uavplan_planner_solve_seconds_count{kind="window",outcome="ok"} 2.0' in text
    for line in text.splitlines():  # every sample line is "name{labels} number"
        if line and not line.startswith("#"):
            float(line.rsplit(" ", 1)[1])


# --- fuzzing: no input may produce a 5xx ---------------------------------------------------

_json_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**9), 10**9),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
)
_json = st.recursive(
    _json_leaf,
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4),
    max_leaves=12,
)
_paths = st.sampled_from(
    [
        "goal",
        "state.position",
        "state.velocity",
        "state.time",
        "objective",
        "segments",
        "limits",
        "field_of_view",
        "aircraft",
        "safety_margin",
        "backup",
        "hold_horizon",
        "warm_start",
        "warm_start_backup",
        "time_budget_ms",
        "samples_hz",
        "static_obstacles.0.radius",
        "static_obstacles.0.center",
        "dynamic_obstacles.0.velocity",
        "dynamic_obstacles",
    ]
)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutations=st.lists(st.tuples(_paths, _json), min_size=1, max_size=3))
def test_fuzzed_requests_never_5xx(client: TestClient, mutations: list[tuple[str, Any]]) -> None:
    req = BASE
    for path, value in mutations:
        try:
            req = _set(req, path, value)
        except (TypeError, KeyError, IndexError, ValueError):
            continue
    body = json.dumps({**req, "time_budget_ms": req.get("time_budget_ms", 300)})
    r = client.post("/plan", content=body, headers={"content-type": "application/json"})
    assert r.status_code in (200, 422), r.text
    if r.status_code != 200:
        assert_error(r, r.status_code, None)


# --- schema-driven fuzzing (schemathesis, in-process) --------------------------------


@pytest.mark.parametrize("mode", ["positive", "negative"])
def test_schemathesis_no_server_errors_and_responses_conform(mode: str) -> None:
    """Cases generated from /openapi.json: no 5xx (a budget too small is a 422), and every
    response conforms to the documented schema. Semantic rules the schema cannot state
    (non-zero velocity, start outside obstacles) may reject schema-valid data with 422."""
    schemathesis = pytest.importorskip("schemathesis")
    from schemathesis.checks import not_a_server_error
    from schemathesis.specs.openapi.checks import positive_data_acceptance

    app = create_app(Settings(max_time_budget_ms=300, max_mission_budget_ms=300))
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    seen: dict[int, int] = {}
    for result in schema.get_all_operations():
        operation = result.ok()
        has_input = operation.method.upper() == "POST" or operation.query or operation.path_parameters
        if mode == "negative" and not has_input:
            continue  # nothing to make invalid in a GET without parameters

        @settings(max_examples=40, deadline=None, database=None, suppress_health_check=list(HealthCheck))
        @given(case=operation.as_strategy(generation_mode=schemathesis.GenerationMode(mode)))
        def check(case: Any) -> None:
            response = case.call()
            seen[response.status_code] = seen.get(response.status_code, 0) + 1
            assert response.status_code < 500, response.text
            case.validate_response(response, excluded_checks=[not_a_server_error, positive_data_acceptance])

        check()
    assert seen.get(422 if mode == "negative" else 200), seen


# --- a real server ----------------------------------------------------------------


# --- guidance (issue 8) ----------------------------------------------------------

TRAPS = uavplan.trap_scenarios("length")
WALL = next(t for t in TRAPS if t["name"].startswith("wall"))


@pytest.mark.parametrize("guidance", ["paper", "shortest_path"])
def test_plan_cost_to_go_follows_the_guidance(client: TestClient, guidance: str) -> None:
    req = {
        "state": {"position": [20.0, 20.0], "velocity": [8.0, 8.0], "time": 0.0},
        "goal": WALL["goal"],
        "static_obstacles": WALL["static_obstacles"],
        "objective": "length",
        "guidance": guidance,
        "start_policy": "first_feasible",
    }
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "ok" and isinstance(doc["room_to_hold"], bool)
    report = verify_window(doc, req)
    assert report.ok, report.violations
    cp = np.array([s["control_points"] for s in doc["segments"]], dtype=float)
    last = cp[-1, 2]
    cost_to_go = doc["objective_value"] - float(np.sum(arc_length(cp)))
    straight = math.dist(last, WALL["goal"])
    around = shortest_path(last, WALL["goal"], WALL["static_obstacles"]).length  # independent
    assert around > straight + 1e-3
    expected = around if guidance == "shortest_path" else straight
    assert math.isclose(cost_to_go, expected, rel_tol=1e-6), (cost_to_go, expected, straight, around)


def test_mission_with_shortest_path_guidance_leaves_a_u_trap(client: TestClient) -> None:
    trap = [t for t in TRAPS if t["name"].startswith("u-trap")][-1]  # the deepest
    body = {**trap, "guidance": "shortest_path", "start_policy": "first_feasible"}
    r = client.post("/missions", json=body)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "reached_goal" and doc["reached_goal"], (doc["status"], doc["reason"])
    report = verify_mission(doc, trap)
    assert report.ok, report.violations
    assert type(doc["reroutes"]) is int and doc["reroutes"] >= 0
    # a window with a fresh plan says whether it holds; one that flew the previous plan has none to judge
    assert doc["windows"] and any(w["outcome"] == "planned" for w in doc["windows"])
    for w in doc["windows"]:
        assert w["outcome"] in ("planned", "flew_previous_plan"), w
        assert isinstance(w["room_to_hold"], bool) == (w["outcome"] == "planned"), w


@pytest.mark.parametrize(
    ("field", "allowed"), [("guidance", "shortest_path"), ("start_policy", "first_feasible")]
)
def test_bad_guidance_or_start_policy_is_422_naming_it(client: TestClient, field: str, allowed: str) -> None:
    assert_error(client.post("/plan", json={**window_request(), field: "bogus"}), 422, field, allowed)
    mission = {**scenarios.figure9("paper"), field: "bogus"}
    assert_error(client.post("/missions", json=mission), 422, field, allowed)


def test_room_to_hold_is_a_strict_boolean_and_reaches_the_planner(client: TestClient) -> None:
    for bad in ("yes", 1, None):
        plan = {**window_request(), "room_to_hold": bad}
        assert_error(client.post("/plan", json=plan), 422, "room_to_hold")
        mission = {**scenarios.figure9("paper"), "room_to_hold": bad}
        assert_error(client.post("/missions", json=mission), 422, "room_to_hold")
    # Off, the planner still reports whether the plan it chose holds, as a boolean.
    for prefer in (True, False):
        resp = client.post("/plan", json={**window_request(), "room_to_hold": prefer})
        assert resp.status_code == 200, resp.text
        assert isinstance(resp.json()["room_to_hold"], bool)


# --- viability tail ---------------------------------------------------------------

MAX_TAIL = uavplan.defaults()["max_viability_tail"]


def _in_view(req: dict[str, Any]) -> list[dict[str, Any]]:
    """The static obstacles of ``req`` within the default field of view of its start (the verifier's
    own reckoning of the documented default)."""
    d = uavplan.defaults()
    fov = default_field_of_view(d["limits"], d["segments_per_window"], d["backup"])
    p = np.asarray(req["state"]["position"], dtype=float)
    return [
        o for o in req["static_obstacles"] if np.linalg.norm(np.asarray(o["center"]) - p) - o["radius"] <= fov
    ]


def test_plan_with_a_viability_tail_returns_it_apart_from_the_segments(client: TestClient) -> None:
    from uavplan.service.schemas import PlanResponse

    req = window_request(viability_tail=1, samples_hz=10)
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert not doc["reached_goal"]
    assert len(doc["segments"]) == uavplan.defaults()["segments_per_window"]
    assert len(doc["tail"]) == 1
    parsed = PlanResponse.model_validate(doc)  # the documented response schema
    assert len(parsed.tail) == 1 and len(parsed.tail[0].control_points) == 3
    assert set(doc["tail"][0]) >= {"control_points", "start_time", "end_time", "length", "speed"}
    assert doc["tail"][0]["start_time"] == pytest.approx(doc["segments"][-1]["end_time"])
    # the plan alone is verified against everything sent; plan + tail against what is in view
    assert verify_window(doc, req).ok
    whole = {"segments": doc["segments"] + doc["tail"]}
    report = verify_window(whole, {**req, "static_obstacles": _in_view(req)})
    assert report.ok, report.violations  # includes C0/C1 between the last segment and the tail
    # the samples are of the plan only: the tail is never flown
    horizon = doc["segments"][-1]["end_time"] - doc["segments"][0]["start_time"]
    assert len(doc["samples"]) == round(10 * horizon) + 1
    assert doc["samples"][-1]["position"] == pytest.approx(doc["segments"][-1]["control_points"][2])
    # the default has no tail
    default = client.post("/plan", json=window_request()).json()
    assert len(default["tail"]) == uavplan.defaults()["viability_tail"]


def test_longest_window_and_tail_warm_start_the_next_window(client: TestClient) -> None:
    d = uavplan.defaults()
    m, n = d["max_segments_per_window"], MAX_TAIL
    req = {"state": {"position": [0.0, 0.0], "velocity": [12.0, 0.0]}, "goal": [1000.0, 0.0]}
    first = client.post("/plan", json={**req, "segments": m, "viability_tail": n}).json()
    assert len(first["segments"]) == m and len(first["tail"]) == n
    # as the response documents: segments[1:], then the tail (more than a window's segments)
    warm = first["segments"][1:] + first["tail"]
    p = first["segments"][0]["control_points"]
    state = {"position": p[2], "velocity": [2 * (p[2][0] - p[1][0]), 2 * (p[2][1] - p[1][1])], "time": 1.0}
    nxt = {**req, "state": state, "segments": m, "viability_tail": n, "warm_start": warm}
    r = client.post("/plan", json=nxt)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert len(doc["segments"]) == m and len(doc["tail"]) == n
    report = verify_window({"segments": doc["segments"] + doc["tail"]}, nxt, check_start_time=False)
    assert report.ok, report.violations


def test_viability_tail_is_a_bounded_strict_integer(client: TestClient) -> None:
    for bad in (-1, MAX_TAIL + 1, True, "1", 1.5, None):
        plan = {**window_request(), "viability_tail": bad}
        assert_error(client.post("/plan", json=plan), 422, "viability_tail")
        mission = {**scenarios.figure9("paper"), "viability_tail": bad}
        assert_error(client.post("/missions", json=mission), 422, "viability_tail")


def test_mission_with_a_viability_tail_is_planned_with_it_and_verified(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[dict[str, Any]] = []
    real = uavplan.plan_mission

    def spy(doc: dict[str, Any], **kw: Any) -> uavplan.MissionResult:
        seen.append(doc)
        return real(doc, **kw)

    monkeypatch.setattr(uavplan, "plan_mission", spy)
    scenario = scenarios.figure10("paper")
    r = client.post("/missions", json={**scenario, "viability_tail": 1})
    assert r.status_code == 200, r.text
    assert [d["viability_tail"] for d in seen] == [1]  # it reached the planner's document
    doc = r.json()
    assert doc["status"] == "reached_goal" and doc["reached_goal"]
    assert doc["windows"] and doc["metrics"]["segments"] == len(doc["segments"])
    report = verify_mission(doc, scenario)
    assert report.ok, report.violations


def test_openapi_lists_viability_tail(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    components = spec["components"]["schemas"]
    for path in ("/plan", "/missions"):
        ref = spec["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"]
        prop = components[ref.rsplit("/", 1)[-1]]["properties"]["viability_tail"]
        assert prop["type"] == "integer", (path, prop)
        assert prop["minimum"] == 0 and prop["maximum"] == MAX_TAIL, (path, prop)
        assert prop["default"] == uavplan.defaults()["viability_tail"], (path, prop)
    tail = components["PlanResponse"]["properties"]["tail"]
    assert tail["items"] == components["PlanResponse"]["properties"]["segments"]["items"]
    assert tail["description"]


def test_openapi_lists_the_backup_settings_and_answers(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    components = spec["components"]["schemas"]
    d = uavplan.defaults()
    bound = next(b for b in d["bounds"] if b["field"] == "hold_horizon")
    for path in ("/plan", "/missions"):
        ref = spec["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"]
        props = components[ref.rsplit("/", 1)[-1]]["properties"]
        assert props["backup"]["type"] == "boolean" and props["backup"]["default"] == d["backup"]
        hold = props["hold_horizon"]
        assert hold["default"] == d["hold_horizon"], (path, hold)
        assert hold["exclusiveMinimum"] == bound["min"] and hold["maximum"] == bound["max"], (path, hold)
    plan = components["PlanResponse"]["properties"]
    assert plan["backup"]["items"] == plan["segments"]["items"] and plan["backup"]["description"]
    assert set(plan["status"]["enum"]) == {"ok", "deadline", "continue", "infeasible"}
    mission = components["MissionResponse"]["properties"]
    assert set(mission["status"]["enum"]) == {
        "reached_goal",
        "holding",
        "no_safe_plan",
        "step_budget_exhausted",
        "deadline",
    }
    assert set(components["SegmentOut"]["properties"]) >= {"min_speed", "max_speed"}


def test_openapi_lists_guidance_on_plan_and_scenario(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]

    def request_schema(path: str) -> dict:
        ref = spec["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]["$ref"]
        return schemas[ref.rsplit("/", 1)[-1]]

    for path in ("/plan", "/missions"):  # PlanRequest and the scenario document
        props = request_schema(path)["properties"]
        assert props["guidance"]["enum"] == ["paper", "shortest_path"], (path, props["guidance"])
        assert props["guidance"]["default"] == uavplan.defaults()["guidance"]
        assert props["start_policy"]["enum"] == ["paper", "first_feasible"], (path, props["start_policy"])
    assert request_schema("/plan")["title"] == "PlanRequest"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def live_server() -> Iterator[str]:
    port = _free_port()
    # A queue long enough for all 8 concurrent clients below, even if they all reach one worker
    # (a shorter one answers the excess 429 at once: tests/test_overload.py).
    env = {
        **os.environ,
        "UAVPLAN_API_KEY": "live-key",
        "UAVPLAN_DEFAULT_TIME_BUDGET_MS": "10000",
        "UAVPLAN_SOLVER_QUEUE": "8",
    }
    cmd = [
        sys.executable,
        "-m",
        "uavplan.cli",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--workers",
        "2",
    ]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    url = f"http://127.0.0.1:{port}"
    try:
        wait_until_healthy(proc, url)
        yield url
    finally:
        stop_server(proc)


def test_real_uvicorn_serves_a_plan(live_server: str) -> None:
    with httpx.Client(base_url=live_server, timeout=10.0) as http:
        req = window_request()
        assert http.post("/plan", json=req).status_code == 401
        r = http.post("/plan", json=req, headers={"X-API-Key": "live-key"})
        assert r.status_code == 200, r.text
        assert verify_window(r.json(), req).ok
        assert http.get("/readyz").json()["status"] == "ready"

    # Concurrent clients on two workers: every request answered, none lost or failed.
    bodies = [window_request(scenarios.paper_random(seed)) for seed in range(1, 9)]
    with httpx.Client(base_url=live_server, timeout=30.0, headers={"X-API-Key": "live-key"}) as http:
        with ThreadPoolExecutor(max_workers=8) as pool:
            codes = list(pool.map(lambda b: http.post("/plan", json=b).status_code, bodies))
    assert codes == [200] * 8


def test_a_mid_flight_window_with_a_bad_goal_is_refused_not_flown_on(client: TestClient) -> None:
    # With a warm start and backup that still verify, a window without a new plan answers
    # "continue"; a window whose input is bad must be refused all the same (it once flew on).
    window = mid_mission_windows(seeds=[5], per_mission=1)[0]
    assert window["warm_start_backup"], "the window has a backup to fly on"
    inside = {**window, "goal": window["static_obstacles"][0]["center"]}
    assert_error(client.post("/plan", json=inside), 422, "goal", "lies inside")


def test_a_solve_budget_bounds_a_window_that_can_fly_on_and_is_validated(client: TestClient) -> None:
    windows = mid_mission_windows(seeds=range(1, 6), per_mission=3)
    spent = 0
    for window in windows:
        doc = client.post("/plan", json={**window, "solve_budget": 1}).json()
        assert doc["stats"]["solves"] <= 1, doc["stats"]
        assert doc["status"] in ("ok", "continue"), doc
        # A window that flies on still reports the core's time on it, its solve included.
        stats = doc["stats"]
        assert 0 < stats["solve_time_ms"] and stats["solver_time_ms"] <= stats["solve_time_ms"]
        spent += doc["stats"]["solve_budget_spent"]
        report = verify_window(doc, window, check_start_time=False)
        assert report.ok, report.violations
    assert spent > 0, "one solve a window leaves some windows short"
    # Without a backup to fall back on, the budget does not bind: a first window plans in full.
    first = window_request()
    doc = client.post("/plan", json={**first, "solve_budget": 1}).json()
    assert doc["status"] == "ok" and doc["stats"]["solves"] > 1
    assert doc["stats"]["solve_budget_spent"] is False
    for bad in (0, 10_001, 2.5):
        assert_error(client.post("/plan", json={**first, "solve_budget": bad}), 422, "solve_budget")


def carried_on(client: TestClient, window: dict[str, Any], tries: int) -> list[dict[str, Any]]:
    """The answers to ``window`` sent again and again, each carrying on the last one's rescue
    (``resume_rescue_after``), until one is not ``continue`` or ``tries`` are spent."""
    answers = [client.post("/plan", json=window).json()]
    while answers[-1]["status"] == "continue" and len(answers) < tries:
        cursor = answers[-1]["resume_rescue_after"]
        answers.append(client.post("/plan", json={**window, "resume_rescue_after": cursor}).json())
    return answers


def test_a_window_cut_short_carries_its_rescue_on_into_the_next(client: TestClient) -> None:
    # A budgeted window that finds no plan answers continue with where its rescue stopped; sent
    # back, the next window tries the guesses after those instead of the same ones again.
    found = None
    for window in mid_mission_windows(seeds=range(1, 21), per_mission=8):
        window = {**window, "solve_budget": 8}
        answers = carried_on(client, window, tries=6)
        if len(answers) > 1 and answers[-1]["status"] == "ok":
            found = window, answers
            break
    assert found is not None, "some window cut short finds its plan by carrying the rescue on"
    window, answers = found
    cursors = [a["resume_rescue_after"] for a in answers[:-1]]
    assert cursors[0] > 0 and all(a < b for a, b in itertools.pairwise(cursors)), cursors
    assert answers[-1]["resume_rescue_after"] == 0
    report = verify_window(answers[-1], window, check_start_time=False)
    assert report.ok, report.violations
    # Searched afresh, the same window stops where it stopped before: only carrying on found it.
    again = client.post("/plan", json=window).json()
    assert again["status"] == "continue" and again["resume_rescue_after"] == cursors[0]
    for bad in (-1, 1_000_001, 2.5, "3"):
        assert_error(
            client.post("/plan", json={**window, "resume_rescue_after": bad}), 422, "resume_rescue_after"
        )
