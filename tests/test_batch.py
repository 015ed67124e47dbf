"""``POST /plan/batch``: independent windows planned across the solver threads, each answered as
``POST /plan`` answers it, in order; one bad window gets its own error entry."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from typing import Any

import pytest
from conftest import verify_window
from fastapi.testclient import TestClient
from uavplan import scenarios
from uavplan.service import schemas
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.load import mid_mission_windows

#: A closed ring of circles 7 m from the start: no window can leave it (tests/test_api.py).
RING = [
    {"center": [10.0 * math.cos(2 * math.pi * k / 40), 10.0 * math.sin(2 * math.pi * k / 40)], "radius": 3.0}
    for k in range(40)
]


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with pytest.MonkeyPatch.context() as mp:
        for name in list(os.environ):
            if name.startswith("UAVPLAN_"):
                mp.delenv(name)
        with TestClient(create_app(Settings(api_key=None, solver_threads=2))) as c:
            yield c


def verified(answer: dict[str, Any], window: dict[str, Any]) -> None:
    """The answer's committed plan and backup pass the independent verifier against the window."""
    report = verify_window(answer, window, check_start_time=False)
    assert report.ok, report.violations


def test_each_window_is_answered_in_order_exactly_as_plan_answers_it(client: TestClient) -> None:
    windows = mid_mission_windows(seeds=range(1, 4), per_mission=3)
    assert len(windows) == 9 and any("warm_start" in w for w in windows)
    r = client.post("/plan/batch", json={"windows": windows})
    assert r.status_code == 200, r.text
    results = r.json()["results"]
    assert len(results) == len(windows)
    for window, got in zip(windows, results, strict=True):
        alone = client.post("/plan", json=window).json()
        # "continue": the window's solve budget ran out, and the previous plan is flown on.
        assert got["status"] == alone["status"] and got["status"] in ("ok", "continue")
        # The same window alone gives the same plan: entries are not mixed up or altered.
        assert got["segments"] == alone["segments"]
        assert got["backup"] == alone["backup"]
        verified(got, window)


def test_one_bad_window_gets_its_own_error_entry_and_the_rest_are_planned(client: TestClient) -> None:
    good = mid_mission_windows(seeds=[5], per_mission=2)
    bad_goal = {**good[0], "goal": [float("1e9"), 0.0]}
    no_state = {k: v for k, v in good[0].items() if k != "state"}
    inside = {**good[0], "goal": good[0]["static_obstacles"][0]["center"]}
    windows = [good[0], no_state, bad_goal, good[1], inside, "not a window"]
    r = client.post("/plan/batch", json={"windows": windows})
    assert r.status_code == 200, r.text
    results = r.json()["results"]
    assert [e["status"] for e in results] == ["ok", "error", "error", "ok", "error", "error"]
    fields = {i: [d["field"] for d in results[i]["detail"]] for i in (1, 2, 4, 5)}
    assert fields[1] == ["windows.1.state"]
    assert fields[2] and all(f.startswith("windows.2.goal") for f in fields[2])
    assert fields[4] == ["windows.4.goal"] and "lies inside" in results[4]["detail"][0]["reason"]
    assert fields[5] == ["windows.5"]
    assert all(results[i]["status_code"] == 422 for i in fields)
    verified(results[0], good[0])
    verified(results[3], good[1])


def test_an_infeasible_window_and_a_budget_too_small_answer_as_plan_does(client: TestClient) -> None:
    trapped = {"state": {"position": [0, 0]}, "goal": [100, 100], "static_obstacles": RING}
    results = client.post(
        "/plan/batch", json={"windows": [trapped, {**trapped, "time_budget_ms": 1}]}
    ).json()["results"]
    assert results[0]["status"] == "infeasible" and results[0]["segments"] == []
    assert results[1]["status"] == "error" and results[1]["status_code"] == 422
    assert results[1]["detail"][0]["field"] == "windows.1.time_budget_ms"
    assert "too small to plan" in results[1]["detail"][0]["reason"]


def test_a_batch_needs_between_one_and_the_cap_of_windows(client: TestClient) -> None:
    for windows in ([], [{}] * (schemas.MAX_BATCH_WINDOWS + 1)):
        r = client.post("/plan/batch", json={"windows": windows})
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["field"] == "windows"


def test_a_batch_is_refused_at_once_when_the_solver_slots_and_queue_are_full() -> None:
    with TestClient(create_app(Settings(api_key=None, solver_threads=1, solver_queue=0))) as c:
        pool = c.app.state.solver_pool  # type: ignore[attr-defined]
        pool._admitted = pool.slots + pool.queue  # every slot taken, as by solves in flight
        try:
            r = c.post("/plan/batch", json={"windows": mid_mission_windows(seeds=[1], per_mission=1)})
        finally:
            pool._admitted = 0
        assert r.status_code == 429 and "Retry-After" in r.headers


def test_the_openapi_schema_describes_the_batch(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    op = spec["paths"]["/plan/batch"]["post"]
    body = op["requestBody"]["content"]["application/json"]["schema"]["$ref"].rsplit("/", 1)[-1]
    windows = spec["components"]["schemas"][body]["properties"]["windows"]
    assert "PlanRequest" in windows["description"] and "PlanRequest" in spec["components"]["schemas"]
    assert windows["maxItems"] == schemas.MAX_BATCH_WINDOWS
    assert op["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith(
        "PlanBatchResponse"
    )


def test_windows_of_generated_missions_are_mid_flight() -> None:
    windows = mid_mission_windows(seeds=[2], per_mission=4)
    times = [w["state"]["time"] for w in windows]
    assert times == sorted(times) and times[0] > 0, "every window is after the first"
    doc = scenarios.paper_random(2)
    assert all(w["goal"] == doc["goal"] for w in windows)
