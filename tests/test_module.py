"""The Python module's API: value types, numpy in and out, errors, threads."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import uavplan
from uavplan import scenarios

from bench.verifier import verify_mission, verify_path

STATICS = [{"center": [40.0, 40.0], "radius": 6.0}, {"center": [20.0, 10.0], "radius": 4.0}]


def window(**kw):
    args = {
        "state": {"position": [0.0, 0.0], "velocity": [9.0, 9.0], "time": 0.0},
        "goal": [100.0, 100.0],
        "static_obstacles": STATICS,
    }
    args.update(kw)
    return uavplan.plan_window(**args)


def test_window_returns_verified_segments_as_numpy():
    r = window()
    assert r.control_points.shape == (3, 3, 2)
    assert r.control_points.dtype == np.float64
    assert r.commit == 1 and r.status == "ok"
    np.testing.assert_allclose(r.control_points[0, 0], [0.0, 0.0])
    # C1 with the given state: B'(0) = v Δt.
    np.testing.assert_allclose(2 * (r.control_points[0, 1] - r.control_points[0, 0]), [9.0, 9.0])
    report = verify_path(
        r.control_points,
        r.start_times,
        static_obstacles=STATICS,
        start=[0.0, 0.0],
        check_goal=False,
    )
    assert report.ok, report.violations
    assert r.min_clearance >= 0.0


def test_typed_values_and_numpy_obstacles_give_the_same_plan():
    typed = uavplan.plan_window(
        uavplan.State(position=(0.0, 0.0), velocity=(9.0, 9.0)),
        np.array([100.0, 100.0]),
        np.array([[40.0, 40.0, 6.0], [20.0, 10.0, 4.0]]),
        limits=uavplan.Limits(),
        aircraft=uavplan.Aircraft(),
    )
    plain = window()
    np.testing.assert_allclose(typed.control_points, plain.control_points)


def test_warm_start_round_trips_numpy_control_points():
    first = window()
    nxt = first.control_points[1:]
    r = uavplan.plan_window(
        {"position": nxt[0, 0].tolist(), "velocity": (2 * (nxt[0, 1] - nxt[0, 0])).tolist(), "time": 1.0},
        [100.0, 100.0],
        STATICS,
        warm_start=nxt,
    )
    assert r.control_points.shape[1:] == (3, 2)
    np.testing.assert_allclose(r.control_points[0, 0], nxt[0, 0])


def test_samples_follow_the_curve():
    r = window()
    rows = r.sample(10.0)
    assert rows.shape[1] == 6
    assert rows[0, 0] == 0.0 and math.isclose(rows[-1, 0], r.segments[-1]["end_time"])
    np.testing.assert_allclose(rows[-1, 1:3], r.control_points[-1, 2], atol=1e-9)
    speed = np.hypot(rows[:, 3], rows[:, 4])
    assert speed.min() > 0.0
    with pytest.raises(uavplan.InvalidInputError) as e:
        r.sample(-1.0)
    assert e.value.field == "samples_hz"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"goal": [float("nan"), 1.0]}, "body"),
        ({"static_obstacles": [{"center": [40.0, 40.0], "radius": -1.0}]}, "static_obstacles[0].radius"),
        ({"static_obstacles": [{"center": [40.0, 40.0]}]}, "static_obstacles[0]"),
        ({"limits": {"min_length": 20.0}}, "limits.min_length"),
        ({"segments": 0}, "segments_per_window"),
        ({"segments": 9}, "segments_per_window"),
        ({"objective": "speed"}, "objective"),
        ({"state": {"position": [0.0, 0.0], "velocity": [0.0, 0.0]}}, "state.velocity"),
        ({"static_obstacles": [{"center": [1.0, 1.0], "radius": 3.0}]}, "state.position"),
        ({"goal": [40.0, 40.0]}, "goal"),
        ({"static_obstacles": np.zeros((2, 2))}, "static_obstacles"),
        ({"time_budget_ms": -5.0}, "time_budget_ms"),
    ],
)
def test_bad_input_raises_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError) as e:
        window(**kwargs)
    assert isinstance(e.value, uavplan.InvalidInputError)
    assert e.value.field.startswith(field), (e.value.field, e.value.reason)
    assert e.value.reason


def test_no_safe_plan_raises_infeasible():
    ring = [
        {"center": [9.0 * math.cos(a), 9.0 * math.sin(a)], "radius": 3.0}
        for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ]
    with pytest.raises(uavplan.InfeasibleError):
        window(static_obstacles=ring)
    assert issubclass(uavplan.InfeasibleError, uavplan.PlanningError)


def test_mission_from_a_dict_reaches_the_goal_and_verifies():
    doc = scenarios.figure10("code")
    r = uavplan.plan_mission(doc)
    assert r.status == "reached_goal" and r.reached_goal
    assert r.control_points.shape == (r.metrics["segments"], 3, 2)
    report = verify_mission(r.to_dict(), doc)
    assert report.ok, report.violations
    assert len(r.windows) == r.metrics["segments"]
    assert r.metrics["min_clearance"] >= 0.0


def test_full_knowledge_is_a_feasible_whole_mission():
    doc = scenarios.figure9("code")
    rh = uavplan.plan_mission(doc)
    fk = uavplan.plan_full_knowledge(doc)
    assert fk.mode == "full_knowledge" and fk.reached_goal
    assert verify_mission(fk.to_dict(), doc).ok
    assert fk.metrics["length"] <= rh.metrics["length"] + 1e-6


def test_defaults_are_the_cores():
    d = uavplan.defaults()
    assert d["limits"]["max_length"] == uavplan.Limits().max_length
    assert d["aircraft"]["weight"] == uavplan.Aircraft().weight
    assert 13.0 < d["optimal_speed"] < 14.0


def test_two_threads_give_the_same_answers_as_serial():
    docs = [scenarios.paper_random(seed) for seed in (3, 5, 7, 10)]
    serial = [uavplan.plan_mission(d).control_points for d in docs]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(lambda d: uavplan.plan_mission(d).control_points, docs))
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)
