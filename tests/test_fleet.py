"""Fleets (issue 18): every pair of aircraft kept ``separation`` apart at every instant, backups
included, checked by the independent pairwise verifier (:mod:`bench.fleet_verifier`) and every
aircraft's own path by the independent path verifier (:mod:`bench.verifier`); keep-out radii that
grow, checked against the grown radius at every instant."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
import uavplan
from fastapi.testclient import TestClient
from uavplan.service.app import create_app

from bench.fleet_verifier import growing_clearance, pair_separation, timeline, verify_fleet
from bench.verifier import verify_path

SEPARATION = 10.0
DT = 1.0


def ring(n: int, radius: float, centre: tuple[float, float] = (0.0, 0.0)) -> list[list[float]]:
    return [
        [
            centre[0] + radius * math.cos(2 * math.pi * i / n),
            centre[1] + radius * math.sin(2 * math.pi * i / n),
        ]
        for i in range(n)
    ]


def swap(n: int, radius: float) -> dict[str, Any]:
    """N aircraft on a circle, each flying to the opposite point."""
    pts = ring(n, radius)
    return {"aircraft": [{"id": f"a{i}", "start": p, "goal": [-p[0], -p[1]]} for i, p in enumerate(pts)]}


def crossing(seed: int, n: int) -> dict[str, Any]:
    """N aircraft from a ring around a paper random field to a shuffled set of points across it."""
    field = uavplan._core.scenario("paper", seed)
    rng = np.random.default_rng(seed)
    starts = ring(n, 75.0, (50.0, 50.0))
    order = rng.permutation(n)
    goals = [ring(n, 75.0, (50.0, 50.0))[(i + n // 2) % n] for i in order]
    return {
        "aircraft": [
            {"id": f"c{i}", "start": s, "goal": g, "priority": int(rng.integers(0, 3))}
            for i, (s, g) in enumerate(zip(starts, goals, strict=True))
        ],
        "static_obstacles": field["static_obstacles"],
    }


def check_fleet(doc: dict[str, Any], answer: dict[str, Any]) -> None:
    """The answer's aircraft pairwise separated (backups included) and each path flyable and clear
    of the shared obstacles, by the independent verifiers; the answer's own minimum agrees."""
    separation = doc.get("separation", SEPARATION)
    altitudes = {a["id"]: a.get("altitude") for a in doc["aircraft"]}
    verdict = verify_fleet(answer["aircraft"], separation, DT, altitudes, extra_periods=1)
    assert not verdict.losses, verdict.losses
    assert verdict.sampled_disagreement <= 1e-9  # the exact minimum is never above the samples'
    if answer["min_separation"] is not None:
        assert answer["min_separation"] == pytest.approx(verdict.min_separation, abs=1e-9)
    for a, spec in zip(answer["aircraft"], doc["aircraft"], strict=True):
        chain = a["segments"] + a["backup"]
        if not chain:
            continue
        report = verify_path(
            [s["control_points"] for s in chain],
            [s["start_time"] for s in chain],
            static_obstacles=doc.get("static_obstacles", []),
            dynamic_obstacles=doc.get("dynamic_obstacles", []),
            start=spec["start"],
            goal=spec["goal"] if a["status"] == "reached_goal" else None,
            check_goal=a["status"] == "reached_goal",
            limits=spec.get("limits"),
            check_start_time=False,
            check_speeds=True,
        )
        assert report.ok, (a["id"], report.violations)


@pytest.mark.parametrize(("n", "radius"), [(8, 100.0), (16, 150.0), (32, 150.0)])
def test_antipodal_swaps_keep_separation_and_arrive(n: int, radius: float) -> None:
    doc = swap(n, radius)
    answer = uavplan.plan_fleet_mission(doc)
    check_fleet(doc, answer)
    assert [a["status"] for a in answer["aircraft"]] == ["reached_goal"] * n
    # They do meet in the middle: without deconfliction the straight swaps all cross at the centre.
    assert answer["min_separation"] < 2 * SEPARATION


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_crossing_fleets_among_static_fields(seed: int) -> None:
    doc = crossing(seed, 10)
    answer = uavplan.plan_fleet_mission(doc)
    check_fleet(doc, answer)
    arrived = sum(a["status"] == "reached_goal" for a in answer["aircraft"])
    assert arrived == len(doc["aircraft"]), [(a["id"], a["status"], a["reason"]) for a in answer["aircraft"]]


def test_head_on_pair_passes_at_the_separation() -> None:
    doc = {
        "aircraft": [
            {"id": "east", "start": [0.0, 0.0], "goal": [200.0, 0.0]},
            {"id": "west", "start": [200.0, 0.0], "goal": [0.0, 0.0]},
        ]
    }
    answer = uavplan.plan_fleet_mission(doc)
    check_fleet(doc, answer)
    assert all(a["status"] == "reached_goal" for a in answer["aircraft"])


def test_fast_aircraft_overtakes_a_slow_one() -> None:
    # Same track, a fast time-minimiser starting behind a slow aircraft (6 to 8 m/s).
    slow_limits = {"min_length": 6.0, "max_length": 8.0}
    doc = {
        "aircraft": [
            {"id": "slow", "start": [30.0, 0.0], "goal": [300.0, 0.0], "limits": slow_limits},
            {"id": "fast", "start": [0.0, 0.0], "goal": [310.0, 0.0], "objective": "time", "priority": 1},
        ]
    }
    answer = uavplan.plan_fleet_mission(doc)
    check_fleet(doc, answer)
    by_id = {a["id"]: a for a in answer["aircraft"]}
    assert all(a["status"] == "reached_goal" for a in by_id.values())
    # It did overtake: the fast one arrived first although it started behind and went further.
    assert by_id["fast"]["segments"][-1]["end_time"] < by_id["slow"]["segments"][-1]["end_time"]


def test_separated_altitude_bands_are_not_deconflicted() -> None:
    pair = [
        {"id": "low", "start": [0.0, 0.0], "goal": [200.0, 0.0]},
        {"id": "high", "start": [200.0, 0.0], "goal": [0.0, 0.0]},
    ]
    apart = {"aircraft": [{**pair[0], "altitude": [0.0, 50.0]}, {**pair[1], "altitude": [60.0, 120.0]}]}
    shared = {"aircraft": [{**pair[0], "altitude": [0.0, 50.0]}, {**pair[1], "altitude": [40.0, 120.0]}]}
    a, s = uavplan.plan_fleet_mission(apart), uavplan.plan_fleet_mission(shared)
    lines = [timeline(x, DT) for x in a["aircraft"]]
    assert lines[0] is not None and lines[1] is not None
    closest = pair_separation(lines[0], lines[1])
    assert closest is not None and closest.distance < SEPARATION  # flown straight through each other
    assert a["min_separation"] is None  # no pair shares a band
    check_fleet(shared, s)  # overlapping by 10 m: deconflicted


def fly(answer: dict[str, Any], request: dict[str, Any]) -> dict[str, Any]:
    """The next fleet window's request: each aircraft at the end of its first committed segment."""
    nxt = []
    for a, r in zip(answer["aircraft"], request["aircraft"], strict=True):
        if not a["segments"]:
            nxt.append({**r, "state": {**r["state"], "time": r["state"].get("time", 0.0) + DT}})
            continue
        first = a["segments"][0]
        p0, p1, p2 = (np.asarray(p) for p in first["control_points"])
        velocity = (2.0 * (p2 - p1) / DT).tolist()
        state = {"position": p2.tolist(), "velocity": velocity, "time": first["end_time"]}
        nxt.append({**r, "state": state, "previous": a})
    return {**request, "aircraft": nxt}


def test_fleet_windows_stepped_by_the_caller_stay_separated() -> None:
    # Eight aircraft swapping, stepped window by window through the public call, each answer sent
    # back as `previous`; every step's commitments (plans and backups) are pairwise separated.
    doc = swap(8, 100.0)
    request: dict[str, Any] = {
        "aircraft": [
            {"id": a["id"], "state": {"position": a["start"]}, "goal": a["goal"]} for a in doc["aircraft"]
        ]
    }
    for step in range(12):
        answer = uavplan.plan_fleet_window(request)
        assert all(a["status"] in ("planned", "flew_on") for a in answer["aircraft"]), step
        verdict = verify_fleet(answer["aircraft"], SEPARATION, DT, extra_periods=1)
        assert not verdict.losses, (step, verdict.losses)
        request = fly(answer, request)


def test_starved_fleet_windows_fly_on_their_commitments_and_stay_separated() -> None:
    # Every window of steps 3 to 8 gets a budget too small to plan anything: each aircraft flies on
    # along its previous commitment, which the others had planned around.
    doc = swap(8, 100.0)
    request: dict[str, Any] = {
        "aircraft": [
            {"id": a["id"], "state": {"position": a["start"]}, "goal": a["goal"]} for a in doc["aircraft"]
        ]
    }
    flew_on = 0
    for step in range(12):
        # Six starved steps: past the plan's segments, into the backup and its lap.
        budget = {"time_budget_ms": 1e-6} if 3 <= step <= 8 else {}
        answer = uavplan.plan_fleet_window({**request, **budget})
        flew_on += sum(a["status"] == "flew_on" for a in answer["aircraft"])
        assert all(a["status"] in ("planned", "flew_on") for a in answer["aircraft"]), step
        verdict = verify_fleet(answer["aircraft"], SEPARATION, DT, extra_periods=1)
        assert not verdict.losses, (step, verdict.losses)
        request = fly(answer, {k: v for k, v in request.items() if k != "time_budget_ms"})
    assert flew_on >= 8 * 6 - 2  # (nearly) every window of the starved steps failed and flew on


def growing_mover() -> dict[str, Any]:
    # It crosses ahead of the aircraft: 4 m from its straight line as it passes, so the ungrown
    # circle (3 m) allows flying straight on and the grown one (6.75 m by then) does not.
    return {"center": [30.0, -14.0], "radius": 3.0, "velocity": [0.0, 4.0], "radius_growth": 1.5}


def worst_gap(chain: list[dict[str, Any]], m: dict[str, Any]) -> float:
    """The least clearance of a chain of segment documents to a mover's grown radius."""
    return min(
        growing_clearance(
            s["control_points"],
            s["start_time"],
            DT,
            m["center"],
            m["velocity"],
            m["radius"],
            m["radius_growth"],
        )
        for s in chain
    )


def test_a_growing_mover_is_cleared_at_every_instant() -> None:
    mover = growing_mover()
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0], "time": 0.0}
    result = uavplan.plan_window(state, [140.0, 0.0], dynamic_obstacles=[mover]).to_dict()
    worst = worst_gap(result["segments"] + result["backup"], mover)
    assert worst >= -1e-9
    # The growth is what it planned around: the same window against the ungrown circle passes
    # inside the grown one.
    plain = uavplan.plan_window(
        state, [140.0, 0.0], dynamic_obstacles=[{**mover, "radius_growth": 0.0}]
    ).to_dict()
    ungrown = worst_gap(plain["segments"] + plain["backup"], mover)
    assert ungrown < 0


def test_a_mission_among_growing_movers_is_clear_of_every_grown_radius() -> None:
    movers = [
        {"center": [50.0, -20.0], "radius": 3.0, "velocity": [0.0, 4.0], "radius_growth": 0.5},
        {"center": [20.0, 90.0], "radius": 3.0, "velocity": [3.0, -3.0], "radius_growth": 0.3},
    ]
    scenario = {"start": [0.0, 0.0], "goal": [100.0, 100.0], "dynamic_obstacles": movers}
    result = uavplan.plan_mission(scenario).to_dict()
    assert result["status"] == "reached_goal"
    for m in movers:
        assert worst_gap(result["segments"], m) >= -1e-9


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(create_app())


def test_fleet_routes_answer_and_keep_separation(client: TestClient) -> None:
    doc = {**swap(6, 80.0), "static_obstacles": [{"center": [0.0, 0.0], "radius": 8.0}]}
    r = client.post("/fleet/missions", json=doc)
    assert r.status_code == 200, r.text
    check_fleet(doc, r.json())
    window = {
        "aircraft": [
            {"id": a["id"], "state": {"position": a["start"]}, "goal": a["goal"]} for a in doc["aircraft"]
        ],
        "static_obstacles": doc["static_obstacles"],
    }
    w = client.post("/fleet/plan", json=window)
    assert w.status_code == 200, w.text
    assert [a["order"] for a in w.json()["aircraft"]] == list(range(6))
    assert not verify_fleet(w.json()["aircraft"], SEPARATION, DT, extra_periods=1).losses


def test_priority_orders_the_fleet(client: TestClient) -> None:
    window = {
        "aircraft": [
            {"id": "a", "state": {"position": [0.0, 0.0]}, "goal": [100.0, 0.0], "priority": 1},
            {"id": "b", "state": {"position": [0.0, 50.0]}, "goal": [100.0, 50.0], "priority": 5},
            {"id": "c", "state": {"position": [0.0, 100.0]}, "goal": [100.0, 100.0], "priority": 1},
        ]
    }
    r = client.post("/fleet/plan", json=window)
    assert r.status_code == 200, r.text
    assert [a["order"] for a in r.json()["aircraft"]] == [1, 0, 2]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"aircraft": []}, "aircraft"),
        ({"separation": 0}, "separation"),
        ({"separation": -3}, "separation"),
        ({"start": [1.0, 1.0]}, "start"),
        (
            {"aircraft": [{"id": "x", "start": [0.0, 0.0], "goal": [50.0, 0.0], "altitude": [9.0, 1.0]}]},
            "altitude",
        ),
        (
            {
                "aircraft": [
                    {"id": "x", "start": [0.0, 0.0], "goal": [50.0, 0.0]},
                    {"id": "x", "start": [0.0, 40.0], "goal": [50.0, 40.0]},
                ]
            },
            "aircraft",
        ),
        (
            {
                "aircraft": [
                    {"id": "x", "start": [0.0, 0.0], "goal": [50.0, 0.0]},
                    {"id": "y", "start": [4.0, 0.0], "goal": [50.0, 40.0]},
                ]
            },
            "aircraft.1.start",
        ),
        ({"aircraft": [{"id": "x", "start": [0.0, 0.0], "goal": [50.0, 0.0], "priority": 1.5}]}, "priority"),
    ],
)
def test_bad_fleet_missions_get_a_422_naming_the_field(
    client: TestClient, change: dict[str, Any], field: str
) -> None:
    doc = {**swap(2, 50.0), **change}
    r = client.post("/fleet/missions", json=doc)
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert any(field in f for f in fields), fields


def test_a_fleet_window_with_aircraft_at_different_times_is_refused() -> None:
    request = {
        "aircraft": [
            {"id": "a", "state": {"position": [0.0, 0.0], "time": 0.0}, "goal": [100.0, 0.0]},
            {"id": "b", "state": {"position": [0.0, 50.0], "time": 1.0}, "goal": [100.0, 50.0]},
        ]
    }
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_fleet_window(request)
    assert e.value.field == "aircraft[1].state.time"


def test_cli_flies_a_fleet_file(tmp_path: Any) -> None:
    path = tmp_path / "fleet.json"
    path.write_text(json.dumps(swap(4, 60.0)))
    out = tmp_path / "out.json"
    run = subprocess.run(
        [sys.executable, "-m", "uavplan.cli", "fleet", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    assert "min separation" in run.stdout
    answer = json.loads(out.read_text())
    check_fleet(swap(4, 60.0), answer)


def test_a_plan_keeps_clear_of_another_aircraft_s_predicted_flight() -> None:
    # Another aircraft crosses the straight line to the goal, flying north over x = 40 at 12 m/s.
    other = {
        "segments": [
            {
                "control_points": [[40.0, -30.0 + 12 * k], [40.0, -24.0 + 12 * k], [40.0, -18.0 + 12 * k]],
                "start_time": k,
            }
            for k in range(8)
        ],
        "radius": 10.0,
    }
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0], "time": 0.0}
    result = uavplan.plan_window(state, [140.0, 0.0], trajectory_obstacles=[other]).to_dict()
    ours = {"id": "ours", "segments": result["segments"][: result["backup_follows"]], **_backup(result)}
    verdict = verify_fleet([ours, {"id": "other", "segments": other["segments"]}], 10.0, DT)
    assert not verdict.losses, verdict.losses
    # Without it, the plan flies straight through.
    plain = uavplan.plan_window(state, [140.0, 0.0]).to_dict()
    bare = {"id": "ours", "segments": plain["segments"][: plain["backup_follows"]], **_backup(plain)}
    assert verify_fleet([bare, {"id": "other", "segments": other["segments"]}], 10.0, DT).losses


def _backup(result: dict[str, Any]) -> dict[str, Any]:
    return {"backup": result["backup"], "backup_lap": result["backup_lap"]}


def test_a_trajectory_off_the_window_grid_is_refused() -> None:
    other = {
        "segments": [{"control_points": [[40.0, 0.0], [45.0, 0.0], [50.0, 0.0]], "start_time": 0.5}],
        "radius": 5.0,
    }
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_window({"position": [0.0, 0.0]}, [100.0, 0.0], trajectory_obstacles=[other])
    assert e.value.field == "trajectory_obstacles[0].start_time"
