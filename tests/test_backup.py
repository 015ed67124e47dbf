"""Backups (safety by construction): every receding plan ends in a verified way to hold.

Checked from outside the core, by the independent verifier (bench/verifier.py, which shares no code
with the planner): on random fields, each window's plan up to where its backup branches off, then
the backup, meets every limit (lengths, turn radius, instantaneous speeds, C1 joins) and clears
every obstacle in view; the backup stays inside the sensed disk (so it clears every static obstacle
sent, seen or not) and ends in a lap that closes on itself. A window that finds no new plan
continues on the previous plan and backup when they still verify, and not when an obstacle now
blocks them, through Python and HTTP. Missions end at the goal with nothing left to fly, or hold
on a backup that the verifier clears.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import uavplan
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st
from uavplan import scenarios
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.verifier import default_field_of_view, smallest_holding_pattern, speed_range_exact, verify_path

DEFAULTS = uavplan.defaults()
LIMITS = DEFAULTS["limits"]
MAX_HOLD = next(b["max"] for b in DEFAULTS["bounds"] if b["field"] == "hold_horizon")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(api_key=None))) as c:
        yield c


def ring(radius: float, centre: tuple[float, float] = (0.0, 0.0), n: int = 40, r: float = 3.0) -> list[dict]:
    """A closed ring of ``n`` circles of radius ``r`` round ``centre``."""
    return [
        {
            "center": [
                centre[0] + radius * math.cos(2 * math.pi * k / n),
                centre[1] + radius * math.sin(2 * math.pi * k / n),
            ],
            "radius": r,
        }
        for k in range(n)
    ]


def arrays(segments: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Control points (n, 3, 2), start times and durations of segment documents."""
    cp = np.array([s["control_points"] for s in segments], dtype=float).reshape(-1, 3, 2)
    start = np.array([s["start_time"] for s in segments], dtype=float)
    end = np.array([s["end_time"] for s in segments], dtype=float)
    return cp, start, end - start


def mover_in_view(o: dict[str, Any], position: np.ndarray, t0: float, t1: float, fov: float) -> bool:
    """Whether a moving circle's boundary comes within ``fov`` of ``position`` during [t0, t1]:
    the centre's closest approach, a point moving on a line, in closed form."""
    c0 = np.asarray(o["center"], float) + np.asarray(o["velocity"], float) * t0 - position
    v = np.asarray(o["velocity"], float)
    vv = float(v @ v)
    s = 0.0 if vv == 0.0 else float(np.clip(-(c0 @ v) / vv, 0.0, t1 - t0))
    return float(np.linalg.norm(c0 + v * s)) - o["radius"] <= fov


def grown(obstacles: list[dict[str, Any]], margin: float) -> list[dict[str, Any]]:
    return [{**o, "radius": o["radius"] + margin} for o in obstacles]


def assert_lap_closes(backup: list[dict[str, Any]], lap: int) -> None:
    """The last ``lap`` segments end where they began, with the velocity they began with, over
    equal durations: flying them again repeats them."""
    assert 3 <= lap <= len(backup)
    cp, _, dur = arrays(backup[-lap:])
    np.testing.assert_allclose(cp[-1, 2], cp[0, 0], atol=1e-6)
    np.testing.assert_allclose((cp[-1, 2] - cp[-1, 1]) / dur[-1], (cp[0, 1] - cp[0, 0]) / dur[0], atol=1e-6)
    np.testing.assert_allclose(dur, dur[0], rtol=1e-12)


def assert_backed_up(
    answer: dict[str, Any],
    state: dict[str, Any],
    statics: list[dict[str, Any]],
    movers: list[dict[str, Any]],
    *,
    limits: dict[str, Any],
    fov: float,
    hold_horizon: float,
    margin: float = 0.0,
) -> None:
    """The backup guarantee of one window answer, checked by the verifier alone."""
    follows, lap = answer["backup_follows"], answer["backup_lap"]
    plan, backup = answer["segments"], answer["backup"]
    assert 1 <= follows <= len(plan) and backup
    chain = plan[:follows] + backup
    cp, start, dur = arrays(chain)
    position = np.asarray(state["position"], float)
    t0 = float(state.get("time", 0.0))
    branch = plan[follows - 1]["end_time"]
    # Static obstacles in view, and every mover in view before hold_horizon ends, for all of it.
    seen = [o for o in statics if np.linalg.norm(np.asarray(o["center"]) - position) - o["radius"] <= fov]
    near = [o for o in movers if mover_in_view(o, position, t0, branch + hold_horizon, fov)]
    report = verify_path(
        cp,
        start,
        segment_times=dur,
        start=state["position"],
        start_velocity=state.get("velocity"),
        static_obstacles=grown(seen, margin),
        dynamic_obstacles=grown(near, margin),
        limits=limits,
        check_goal=False,
        check_start_time=False,
        check_speeds=bool(limits["instantaneous_speed_limits"]),
    )
    assert report.ok, report.violations  # limits, C1 at every join (the branch too), contiguous times
    # The backup lies in the sensed disk, so it clears every static obstacle sent, in view or not.
    bcp, bstart, bdur = arrays(backup)
    inside = verify_path(
        bcp,
        bstart,
        segment_times=bdur,
        static_obstacles=statics,
        limits=limits,
        check_goal=False,
        check_start_time=False,
        sensed=(state["position"], fov),
    )
    assert inside.ok, inside.violations
    # It lasts at least hold_horizon past where it branches off, and ends in a closed lap.
    assert backup[-1]["end_time"] >= branch + hold_horizon - 1e-9
    assert backup[0]["start_time"] == pytest.approx(branch)
    assert_lap_closes(backup, lap)
    # Each segment document's speeds are its exact instantaneous speed range.
    slowest, fastest = speed_range_exact(cp, dur)
    assert [s["min_speed"] for s in chain] == pytest.approx(slowest.tolist(), rel=1e-9)
    assert [s["max_speed"] for s in chain] == pytest.approx(fastest.tolist(), rel=1e-9)


# --- the property: every window answer carries a verified backup ---------------------------------


@st.composite
def fields(draw: st.DrawFn) -> dict[str, Any]:
    """A window on a random field: start anywhere in a 100 m square, moving; 0-30 static circles
    and 0-3 movers about it; random m, turn radius, speed-limit mode, hold horizon, margin and
    field of view (the default or a larger one)."""
    coord = st.floats(-40.0, 140.0)
    position = np.array([draw(st.floats(0.0, 100.0)), draw(st.floats(0.0, 100.0))])
    heading = draw(st.floats(-math.pi, math.pi))
    speed = draw(st.floats(10.5, 14.5))
    goal = [draw(st.floats(150.0, 250.0)), draw(st.floats(-50.0, 150.0))]
    time = draw(st.floats(0.0, 30.0))
    statics = [
        {"center": [draw(coord), draw(coord)], "radius": draw(st.floats(2.0, 8.0))}
        for _ in range(draw(st.integers(0, 30)))
    ]
    movers = [
        {
            "center": [draw(coord), draw(coord)],
            "radius": draw(st.floats(2.0, 6.0)),
            "velocity": [draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0))],
        }
        for _ in range(draw(st.integers(0, 3)))
    ]
    margin = draw(st.sampled_from([0.0, 0.5]))
    # Obstacles over the start (now) or the goal are refused as input, not planned round: drop them.
    statics = [
        o
        for o in statics
        if min(math.dist(o["center"], position), math.dist(o["center"], goal)) > o["radius"] + margin + 0.5
    ]
    movers = [
        o
        for o in movers
        if math.dist(np.asarray(o["center"]) + np.asarray(o["velocity"]) * time, position) > o["radius"] + 0.5
    ]
    limits = {
        **LIMITS,
        "min_turn_radius": draw(st.sampled_from([5.0, 8.0])),
        "instantaneous_speed_limits": draw(st.booleans()),
    }
    segments = draw(st.integers(1, 4))
    extra = draw(st.one_of(st.none(), st.floats(0.0, 40.0)))
    return {
        "state": {
            "position": position.tolist(),
            "velocity": [speed * math.cos(heading), speed * math.sin(heading)],
            "time": time,
        },
        "goal": goal,
        "static_obstacles": statics,
        "dynamic_obstacles": movers,
        "limits": limits,
        "segments": segments,
        "hold_horizon": draw(st.floats(1.0, 30.0)),
        "safety_margin": margin,
        "field_of_view": None if extra is None else segments * limits["max_length"] + extra,
    }


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(fields())
def test_every_window_plan_ends_in_a_backup_the_verifier_clears(window: dict[str, Any]) -> None:
    kwargs = {k: v for k, v in window.items() if v is not None}
    try:
        result = uavplan.plan_window(**kwargs)
    except uavplan.InfeasibleError:
        assume(False)  # nothing to check; too many of these fails the health check
        return
    answer = result.to_dict()
    note(f"follows {answer['backup_follows']}, lap {answer['backup_lap']}, backup {len(answer['backup'])}")
    event("reached the goal" if answer["reached_goal"] else f"backup follows {answer['backup_follows']}")
    seen = answer["stats"]["obstacles_in_view"]
    event("obstacles in view: " + ("none" if seen == 0 else "1-4" if seen < 5 else "5 or more"))
    assert answer["status"] == "ok"
    if answer["reached_goal"]:
        assert answer["backup"] == [] and answer["backup_follows"] == 0 and answer["backup_lap"] == 0
        return
    fov = window["field_of_view"] or default_field_of_view(window["limits"], window["segments"])
    assert_backed_up(
        answer,
        window["state"],
        window["static_obstacles"],
        window["dynamic_obstacles"],
        limits=window["limits"],
        fov=fov,
        hold_horizon=window["hold_horizon"],
        margin=window["safety_margin"],
    )
    # The result's backup is the document's, as numpy arrays and samples.
    cp, start, _ = arrays(answer["backup"])
    np.testing.assert_array_equal(result.backup.control_points, cp)
    np.testing.assert_array_equal(result.backup.start_times, start)
    assert result.backup_follows == answer["backup_follows"] and result.backup_lap == answer["backup_lap"]
    assert result.backup.segments == answer["backup"] and not result.backup.reached_goal


def test_the_checks_catch_a_broken_backup() -> None:
    """The property's checks can fail: a real answer passes, and each way of breaking it is caught."""
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0]}
    answer = uavplan.plan_window(state, [300.0, 0.0]).to_dict()
    fov = default_field_of_view(LIMITS, 3)
    check = {"limits": LIMITS, "fov": fov, "hold_horizon": 10.0}
    assert_backed_up(answer, state, [], [], **check)
    # A circle on the lap, whether it was in view or not (it lies in the sensed disk).
    on_lap = {"center": answer["backup"][-1]["control_points"][2], "radius": 1.0}
    with pytest.raises(AssertionError, match="static obstacle"):
        assert_backed_up(answer, state, [on_lap], [], **check)
    # A mover crossing the lap while the hold lasts.
    lap_time = answer["backup"][-1]["end_time"]
    mover = {"center": (np.asarray(on_lap["center"]) - [0.0, 5.0 * lap_time]).tolist(), "radius": 1.0}
    with pytest.raises(AssertionError, match="dynamic obstacle"):
        assert_backed_up(answer, state, [], [{**mover, "velocity": [0.0, 5.0]}], **check)
    # A sensor that saw less than the backup spans.
    with pytest.raises(AssertionError, match="sensed disk"):
        assert_backed_up(answer, state, [], [], **{**check, "fov": 20.0})
    # A lap that does not close, and a backup that does not last.
    broken = {**answer, "backup": [dict(s) for s in answer["backup"]]}
    last = np.asarray(broken["backup"][-1]["control_points"], float)
    broken["backup"][-1]["control_points"] = (last + [[0.0, 0.0], [0.0, 0.0], [0.3, 0.0]]).tolist()
    with pytest.raises(AssertionError):
        assert_backed_up(broken, state, [], [], **check)
    with pytest.raises(AssertionError):
        assert_backed_up(answer, state, [], [], **{**check, "hold_horizon": 1e3})


def test_without_backups_there_is_none() -> None:
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0]}
    r = uavplan.plan_window(state, [300.0, 0.0], backup=False)
    assert r.to_dict()["backup"] == [] and r.backup_follows == 0 and r.backup_lap == 0
    assert r.backup.control_points.shape == (0, 3, 2) and r.backup.sample_count(10) == 0
    on = uavplan.plan_window(state, [300.0, 0.0])
    assert on.backup.control_points.shape[0] > 0 and on.backup_lap >= 3
    # The backup is a path like the result itself: the same getters and sampling.
    assert isinstance(on.backup, uavplan.PlannedPath) and isinstance(on, uavplan.PlannedPath)


def test_the_backup_samples_carry_on_from_the_plan() -> None:
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0]}
    r = uavplan.plan_window(state, [300.0, 0.0], [{"center": [40.0, 20.0], "radius": 6.0}])
    assert r.backup_follows == len(r.segments)
    plan, backup = r.sample(10), r.backup.sample(10)
    assert backup.shape == (r.backup.sample_count(10), 6)
    # The backup starts where and when the plan ends, with its velocity, and ends its lap where
    # the lap began.
    np.testing.assert_allclose(backup[0], plan[-1], atol=1e-9)
    lap_start = r.backup.segments[-r.backup_lap]
    np.testing.assert_allclose(backup[-1, 1:3], lap_start["control_points"][0], atol=1e-6)
    assert backup[-1, 0] == pytest.approx(r.backup.segments[-1]["end_time"])
    speed = np.hypot(backup[:, 3], backup[:, 4])
    assert speed.min() >= LIMITS["min_length"] / LIMITS["segment_time"] * (1 - 1e-6)
    assert speed.max() <= LIMITS["max_length"] / LIMITS["segment_time"] * (1 + 1e-6)


def test_the_default_field_of_view_adds_the_smallest_pattern_when_backups_are_on() -> None:
    """Counted by the answer's ``obstacles_in_view``: two circles just inside and just outside the
    documented default (m * max_length, plus the smallest holding pattern's diameter, derived in
    the verifier from the pattern's geometry), for several limits, backups on and off."""
    cases = [
        {},
        {"instantaneous_speed_limits": False},
        {"min_turn_radius": 12.0},
        {"segment_time": 2.0, "min_length": 20.0, "max_length": 26.0},
    ]
    for change in cases:
        limits = {**LIMITS, **change}
        assert smallest_holding_pattern(limits) is not None
        for backup in (True, False):
            fov = default_field_of_view(limits, 3, backup)
            circles = [
                {"center": [-(fov - 0.01 + 2.0), 0.0], "radius": 2.0},  # boundary 0.01 m inside
                {"center": [0.0, -(fov + 0.01 + 2.0)], "radius": 2.0},  # 0.01 m outside
            ]
            speed = 1.1 * limits["min_length"] / limits["segment_time"]
            state = {"position": [0.0, 0.0], "velocity": [speed, 0.0]}
            r = uavplan.plan_window(state, [400.0, 0.0], circles, limits=limits, backup=backup)
            assert r.stats["obstacles_in_view"] == 1, (change, backup, fov)


def test_limits_without_a_closed_pattern_are_refused_with_backups_only() -> None:
    # No closed lap fits a 60 m turn radius with segments of at most 15 m (the verifier agrees).
    limits = {**LIMITS, "min_turn_radius": 60.0}
    assert smallest_holding_pattern(limits) is None
    state = {"position": [0.0, 0.0], "velocity": [12.0, 0.0]}
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_window(state, [300.0, 0.0], limits=limits)
    assert e.value.field == "limits" and "backup" in e.value.reason
    assert uavplan.plan_window(state, [300.0, 0.0], limits=limits, backup=False).status == "ok"


# --- continue: no new plan, the previous plan and backup still verify ----------------------------

FIELD = [
    {"center": [40.0, 25.0], "radius": 6.0},
    {"center": [70.0, -20.0], "radius": 5.0},
    {"center": [25.0, -30.0], "radius": 4.0},
]
START = {"position": [0.0, 0.0], "velocity": [12.0, 0.0], "time": 0.0}
FAR = [300.0, 0.0]


def first_window() -> tuple[dict[str, Any], dict[str, Any]]:
    """A window answer whose backup follows its whole plan, and the state one segment later."""
    answer = uavplan.plan_window(START, FAR, FIELD).to_dict()
    assert answer["backup_follows"] == len(answer["segments"]) >= 2, "the construction needs a full plan"
    seg = answer["segments"][0]
    p = np.asarray(seg["control_points"], float)
    velocity = 2 * (p[2] - p[1]) / (seg["end_time"] - seg["start_time"])
    state = {"position": p[2].tolist(), "velocity": velocity.tolist(), "time": seg["end_time"]}
    return answer, state


def on_the_backup_lap(answer: dict[str, Any], state: dict[str, Any], within: float) -> list[float]:
    """A point of the backup's lap within ``within`` of the state (so in view from it)."""
    lap = answer["backup"][-answer["backup_lap"] :]
    points = [s["control_points"][2] for s in lap]
    best = min(points, key=lambda p: math.dist(p, state["position"]))
    assert math.dist(best, state["position"]) < within, "the construction needs the lap in view"
    return best


def assert_continues(answer: dict[str, Any], first: dict[str, Any], state: dict[str, Any]) -> None:
    """``answer`` is the previous plan, one segment on, and the previous backup, unchanged."""
    assert answer["status"] == "continue"
    follows = first["backup_follows"]
    rest = first["segments"][1:follows]
    assert [s["control_points"] for s in answer["segments"]] == [s["control_points"] for s in rest]
    assert [s["start_time"] for s in answer["segments"]] == [s["start_time"] for s in rest]
    assert [s["control_points"] for s in answer["backup"]] == [s["control_points"] for s in first["backup"]]
    assert answer["backup_follows"] == len(answer["segments"]) and answer["backup_lap"] == first["backup_lap"]
    assert answer["commit"] == 1 and not answer["reached_goal"]
    assert any("no new plan" in w for w in answer["warnings"]), answer["warnings"]
    # Flyable from the state, C1 into the backup, clear of the field, and the lap still closes.
    cp, start, dur = arrays(answer["segments"] + answer["backup"])
    report = verify_path(
        cp,
        start,
        segment_times=dur,
        start=state["position"],
        start_velocity=state["velocity"],
        static_obstacles=FIELD,
        limits=LIMITS,
        check_goal=False,
        check_start_time=False,
        check_speeds=True,
    )
    assert report.ok, report.violations
    assert_lap_closes(answer["backup"], answer["backup_lap"])


def test_a_spent_budget_continues_on_the_previous_plan_and_backup() -> None:
    first, state = first_window()
    follows = first["backup_follows"]
    warm = {"warm_start": first["segments"][1:follows], "warm_start_backup": first["backup"]}
    # A budget of a microsecond ends before any start is solved: no new plan.
    with pytest.raises(uavplan.DeadlineError):
        uavplan.plan_window(state, FAR, FIELD, warm_start=warm["warm_start"], time_budget_ms=1e-3)
    r = uavplan.plan_window(state, FAR, FIELD, **warm, time_budget_ms=1e-3)
    assert r.status == "continue"
    assert_continues(r.to_dict(), first, state)
    np.testing.assert_array_equal(r.backup.control_points, arrays(first["backup"])[0])
    # A circle on the lap, in view from the state: the previous backup no longer verifies.
    blocker = {"center": on_the_backup_lap(first, state, within=50.0), "radius": 2.0}
    with pytest.raises(uavplan.DeadlineError):
        uavplan.plan_window(state, FAR, [*FIELD, blocker], **warm, time_budget_ms=1e-3)


def test_no_room_for_a_new_backup_continues_on_the_previous_one() -> None:
    """Deterministic: the sensor now sees only 12 m, less than the smallest holding pattern's
    diameter, so no new plan can carry a backup inside what it sees; the previous commitment
    still verifies against what is in view."""
    first, state = first_window()
    diameter = 2 * smallest_holding_pattern(LIMITS)[2]
    assert diameter > 12.0
    follows = first["backup_follows"]
    warm = {"warm_start": first["segments"][1:follows], "warm_start_backup": first["backup"]}
    with pytest.raises(uavplan.InfeasibleError):
        uavplan.plan_window(state, FAR, FIELD, field_of_view=12.0, warm_start=warm["warm_start"])
    r = uavplan.plan_window(state, FAR, FIELD, field_of_view=12.0, **warm)
    assert_continues(r.to_dict(), first, state)
    # A circle on the previous plan's next segment, 6 m ahead: in view, and it blocks the commitment.
    nxt = np.asarray(first["segments"][1]["control_points"], float)
    blocker = {"center": (0.25 * nxt[0] + 0.5 * nxt[1] + 0.25 * nxt[2]).tolist(), "radius": 1.5}
    assert math.dist(blocker["center"], state["position"]) - 1.5 < 12.0
    with pytest.raises(uavplan.InfeasibleError):
        uavplan.plan_window(state, FAR, [*FIELD, blocker], field_of_view=12.0, **warm)


def test_continue_over_http(client: TestClient) -> None:
    base = {"state": START, "goal": FAR, "static_obstacles": FIELD}
    first = client.post("/plan", json=base).json()
    assert first["status"] == "ok" and first["backup_follows"] == len(first["segments"])
    seg = first["segments"][0]
    p = np.asarray(seg["control_points"], float)
    state = {"position": p[2].tolist(), "velocity": (2 * (p[2] - p[1])).tolist(), "time": seg["end_time"]}
    # The answer's segment documents go back as they came (min_speed, max_speed and all).
    nxt = {
        **base,
        "state": state,
        "warm_start": first["segments"][1:],
        "warm_start_backup": first["backup"],
        "time_budget_ms": 0.001,
    }
    r = client.post("/plan", json=nxt)
    assert r.status_code == 200, r.text
    assert_continues(r.json(), first, state)
    # Without the backup there is nothing to continue on: the budget was too small, a 422.
    r = client.post("/plan", json={k: v for k, v in nxt.items() if k != "warm_start_backup"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "time_budget_ms"
    # Blocked on its lap, the previous backup is not continued on.
    blocker = {"center": on_the_backup_lap(first, state, within=50.0), "radius": 2.0}
    r = client.post("/plan", json={**nxt, "static_obstacles": [*FIELD, blocker]})
    assert r.status_code == 422, r.text
    # Deterministically: a 12 m sensor leaves no room for a new backup; continue, or with the
    # next segment blocked, an infeasible answer.
    narrow = {**nxt, "field_of_view": 12.0}
    del narrow["time_budget_ms"]
    r = client.post("/plan", json=narrow)
    assert r.status_code == 200, r.text
    assert_continues(r.json(), first, state)
    q = np.asarray(first["segments"][1]["control_points"], float)
    ahead = {"center": (0.25 * q[0] + 0.5 * q[1] + 0.25 * q[2]).tolist(), "radius": 1.5}
    r = client.post("/plan", json={**narrow, "static_obstacles": [*FIELD, ahead]})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "infeasible" and doc["segments"] == [] and doc["backup"] == []


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("hold_horizon", 0.0),
        ("hold_horizon", -1.0),
        ("hold_horizon", MAX_HOLD + 0.5),
        ("hold_horizon", "long"),
        ("backup", "yes"),
        ("backup", 1),
        ("warm_start_backup", [{"control_points": [[0, 0], [1, 1]]}]),
        ("warm_start_backup", [{"control_points": [[0, 0], [1, 1], [2, 2]], "colour": "red"}]),
    ],
)
def test_bad_backup_settings_are_422_naming_the_field(client: TestClient, path: str, value: Any) -> None:
    r = client.post("/plan", json={"state": START, "goal": FAR, path: value})
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert any(f == path or f.startswith(path + ".") for f in fields), fields
    if path != "warm_start_backup":
        r = client.post("/missions", json={**scenarios.figure9("paper"), path: value})
        assert r.status_code == 422, r.text
        assert any(d["field"] == path for d in r.json()["detail"]), r.text
    if not (path == "warm_start_backup" and "colour" in value[0]):  # the core ignores unknown keys there
        with pytest.raises(uavplan.InvalidInputError) as e:
            uavplan.plan_window(START, FAR, **{path: value})
        assert e.value.field.startswith(path), (e.value.field, e.value.reason)


# --- missions ---------------------------------------------------------------------------------


def assert_holding_is_clear(doc: dict[str, Any], statics: list[dict[str, Any]]) -> None:
    """A holding mission: its flown segments, then the backup it is left on, verified clear of every
    obstacle (to their own radii) and within every limit, C1 throughout, ending in a closed lap."""
    assert doc["status"] == "holding" and not doc["reached_goal"]
    assert doc["reason"] and "no progress" in doc["reason"]
    assert doc["backup"] and doc["segments"]
    assert doc["backup"][0]["start_time"] == pytest.approx(doc["segments"][-1]["end_time"])
    cp, start, dur = arrays(doc["segments"] + doc["backup"])
    report = verify_path(
        cp,
        start,
        segment_times=dur,
        start=[0.0, 0.0],
        static_obstacles=statics,
        limits=LIMITS,
        check_goal=False,
        check_speeds=True,
    )
    assert report.ok, report.violations
    assert_lap_closes(doc["backup"], doc["backup_lap"])
    # Every window planned, flew on along its commitment, or held on it; none failed.
    assert {w["outcome"] for w in doc["windows"]} <= {"planned", "flew_previous_plan", "held"}


GOAL_RING = ring(12.0, centre=(100.0, 100.0), n=24)


def test_a_goal_inside_a_ring_ends_holding_with_a_verified_backup() -> None:
    m = uavplan.plan_mission({"static_obstacles": GOAL_RING})
    assert m.status == "holding" and m.reason and "no progress" in m.reason
    assert m.backup_lap >= 3 and m.backup.control_points.shape[0] >= m.backup_lap
    assert_holding_is_clear(m.to_dict(), GOAL_RING)
    # The flown path got no nearer the goal than the ring lets it.
    ends = m.control_points[:, 2]
    assert np.min(np.linalg.norm(ends - [100.0, 100.0], axis=1)) > 12.0


def test_missions_over_http_arrive_with_nothing_left_or_hold_clear(client: TestClient) -> None:
    paper = scenarios.paper_random(1)
    r = client.post("/missions", json=paper)
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "reached_goal" and doc["backup"] == [] and doc["backup_lap"] == 0
    cp, start, dur = arrays(doc["segments"])
    report = verify_path(cp, start, paper, segment_times=dur, check_speeds=True)
    assert report.ok, report.violations
    # A goal inside a ring: the mission holds, and what it flew and is left on is clear.
    r = client.post("/missions", json={"static_obstacles": GOAL_RING, "samples_hz": 2})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert_holding_is_clear(doc, GOAL_RING)
    # The samples are of the flown path only.
    assert doc["samples"][-1]["t"] == pytest.approx(doc["segments"][-1]["end_time"])


def test_a_start_boxed_in_by_a_ring_has_no_safe_plan(client: TestClient) -> None:
    tight = ring(10.0)
    m = uavplan.plan_mission({"static_obstacles": tight})
    assert m.status == "no_safe_plan" and m.reason and not m.segments
    assert m.backup.control_points.shape == (0, 3, 2) and m.backup_lap == 0
    doc = client.post("/missions", json={"static_obstacles": tight}).json()
    assert doc["status"] == "no_safe_plan" and doc["backup"] == [] and doc["backup_lap"] == 0
