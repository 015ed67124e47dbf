"""The typed Python boundary: no JSON on the planning path, exceptions and
results defined by the Rust extension, sampling done in Rust."""

from __future__ import annotations

import json

import numpy as np
import pytest
import uavplan
from uavplan import _core, scenarios

from bench.verifier import verify_mission


def _refuse(*_args: object, **_kwargs: object) -> None:
    raise AssertionError("JSON was encoded or decoded on the planning path")


@pytest.fixture
def no_json(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(json, "dumps", _refuse)
    monkeypatch.setattr(json, "loads", _refuse)
    monkeypatch.setattr(json, "dump", _refuse)
    monkeypatch.setattr(json, "load", _refuse)


def test_the_patched_json_really_refuses() -> None:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(json, "dumps", _refuse)
        with pytest.raises(AssertionError):
            json.dumps({})


@pytest.mark.usefixtures("no_json")
def test_the_three_planning_calls_and_their_results_use_no_json() -> None:
    statics = np.array([[40.0, 40.0, 6.0], [60.0, 75.0, 5.0]])
    w = uavplan.plan_window({"position": [0, 0], "velocity": [9, 9]}, [100, 100], statics)
    assert w.status == "ok" and w.control_points.shape == (3, 3, 2)
    assert w.to_dict()["segments"][0]["control_points"] == w.control_points[0].tolist()
    assert w.sample(10).shape == (w.sample_count(10), 6)
    doc = scenarios.paper_random(2)
    m = uavplan.plan_mission(doc)
    assert m.reached_goal and m.mode == "receding_horizon" and m.to_dict()["windows"]
    f = uavplan.plan_full_knowledge(doc)
    assert f.reached_goal and f.mode == "full_knowledge"
    assert uavplan.defaults()["limits"]["min_length"] > 0
    assert len(uavplan.trap_scenarios()) == 12


def test_errors_are_the_extensions_classes_with_field_and_reason() -> None:
    assert uavplan.InvalidInputError is _core.InvalidInputError
    assert issubclass(uavplan.InvalidInputError, ValueError)
    for cls in (uavplan.InfeasibleError, uavplan.DeadlineError, uavplan.SolverError):
        assert cls.__module__ == "uavplan._core" and issubclass(cls, uavplan.PlanningError)
    assert issubclass(uavplan.PlanningError, RuntimeError)
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_window({"position": [0, 0]}, [100, 100], limits={"min_length": 20.0})
    assert e.value.field == "limits.min_length" and "max_length" in e.value.reason
    assert str(e.value) == f"invalid limits.min_length: {e.value.reason}"
    made = uavplan.InvalidInputError("samples_hz", "too many")
    assert (made.field, made.reason) == ("samples_hz", "too many")


def test_a_budget_too_small_for_any_plan_is_a_deadline_error() -> None:
    ring = [{"center": [30 * np.cos(a), 30 * np.sin(a)], "radius": 9.0} for a in np.linspace(0, 6, 12)]
    with pytest.raises(uavplan.DeadlineError) as e:
        uavplan.plan_window({"position": [0, 0]}, [100, 100], ring, time_budget_ms=1e-6)
    assert "time budget" in e.value.reason and not isinstance(e.value, uavplan.InfeasibleError)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"room_to_hold": "yes"}, "room_to_hold"),
        ({"viability_tail": True}, "viability_tail"),
        ({"segments": 2.0}, "segments"),
        ({"goal": [float("inf"), 1.0]}, "goal[0]"),
        ({"static_obstacles": [{"center": [40, 40], "radius": float("nan")}]}, "static_obstacles[0].radius"),
        ({"static_obstacles": [{"center": [40, 40], "radius": 5, "colour": "red"}]}, "static_obstacles[0]"),
        ({"static_obstacles": [object()]}, "static_obstacles[0]"),
    ],
)
def test_nothing_is_coerced_silently(kwargs: dict, field: str) -> None:
    """The core reads Python values with the JSON data model the service has:
    a string is no boolean, True is no integer, 2.0 is no count, NaN is refused."""
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_window({"position": [0, 0]}, **{"goal": [100, 100], **kwargs})
    assert e.value.field.startswith(field), (e.value.field, e.value.reason)


def test_numpy_scalars_arrays_and_dataclasses_are_read_as_values() -> None:
    plain = uavplan.plan_window({"position": [0.0, 0.0], "velocity": [9.0, 9.0]}, [100.0, 100.0], segments=3)
    typed = uavplan.plan_window(
        uavplan.State(position=(np.float64(0), np.int64(0)), velocity=(9.0, 9.0)),
        np.array([100.0, 100.0]),
        segments=np.int64(3),
        limits=uavplan.Limits(),
    )
    np.testing.assert_array_equal(plain.control_points, typed.control_points)


def test_rust_sampling_matches_the_curve_and_is_capped() -> None:
    m = uavplan.plan_mission(scenarios.paper_random(3))
    rows = m.sample(7.0)
    assert rows.shape == (m.sample_count(7.0), 6)
    cp = m.control_points
    assert np.allclose(rows[0, 1:3], cp[0, 0]) and np.allclose(rows[-1, 1:3], cp[-1, 2])
    # Every sample lies on the segment its time falls in, at the Bezier point.
    starts, dt = m.start_times, m.segments[0]["end_time"] - m.segments[0]["start_time"]
    for t, x, y, vx, vy, heading in rows:
        i = min(int(np.searchsorted(starts, t, side="right")) - 1, len(cp) - 1)
        s = (t - starts[i]) / dt
        p = (1 - s) ** 2 * cp[i, 0] + 2 * (1 - s) * s * cp[i, 1] + s**2 * cp[i, 2]
        v = (2 * (1 - s) * (cp[i, 1] - cp[i, 0]) + 2 * s * (cp[i, 2] - cp[i, 1])) / dt
        assert np.allclose([x, y], p, atol=1e-9) and np.allclose([vx, vy], v, atol=1e-9)
        assert abs(heading - np.arctan2(vy, vx)) < 1e-12
    with pytest.raises(uavplan.InvalidInputError) as e:
        m.sample(1000.0, max_samples=10)
    assert e.value.field == "samples_hz"
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(uavplan.InvalidInputError):
            m.sample(bad)
    assert verify_mission(m.to_dict(), scenarios.paper_random(3)).ok


def test_the_guide_cache_belongs_to_its_planner_handle_and_is_bounded() -> None:
    """Windows that build their own guide keep it in their handle's cache, never in a process global."""
    small, other = uavplan.Planner(guide_cache_maps=2), uavplan.Planner()
    for k in range(3):  # three different maps
        statics = [{"center": [40.0 + k, 40.0], "radius": 6.0}]
        r = uavplan.plan_window({"position": [0, 0]}, [100, 100], statics, planner=small)
        assert r.to_dict()["guidance"] == "shortest_path"
    assert small.guides_held == 2 and other.guides_held == 0
    uavplan.plan_window({"position": [0, 0]}, [100, 100], [{"center": [50, 50], "radius": 5}], planner=other)
    assert other.guides_held == 1 and small.guides_held == 2
    off = uavplan.Planner(guide_cache_maps=0)
    uavplan.plan_window({"position": [0, 0]}, [100, 100], [{"center": [50, 50], "radius": 5}], planner=off)
    assert off.guides_held == 0
