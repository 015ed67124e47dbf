"""The OMPL baseline (bench/ompl_baseline.py): exact segment checks, and RRT* on small fields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench import ompl_baseline as om
from bench.tangent_graph import shortest_path


def _seg_point_distance(a, b, c, iters: int = 200) -> float:
    """Distance from point c to segment a-b by golden-section search on t (convex in t)."""
    a, b, c = (np.asarray(x, float) for x in (a, b, c))
    lo, hi = 0.0, 1.0
    g = (math.sqrt(5) - 1) / 2

    def f(t: float) -> float:
        return float(np.linalg.norm(a + t * (b - a) - c))

    for _ in range(iters):
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        if f(m1) < f(m2):
            hi = m2
        else:
            lo = m1
    return min(f(0.0), f(1.0), f(0.5 * (lo + hi)))


def test_segment_clear_matches_a_brute_force_distance():
    rng = np.random.default_rng(7)
    decided = 0
    for _ in range(400):
        a, b = rng.uniform(-20, 20, 2), rng.uniform(-20, 20, 2)
        circ = np.column_stack([rng.uniform(-15, 15, (3, 2)), rng.uniform(1, 8, 3)])
        margin = min(_seg_point_distance(a, b, c[:2]) - c[2] for c in circ)
        if abs(margin) < 1e-6:
            continue
        decided += 1
        assert om.segment_clear(a, b, circ) == (margin > 0), (a, b, circ, margin)
    assert decided > 300


def test_segment_clear_catches_a_crossing_between_clear_end_points():
    circ = np.array([[10.0, 0.0, 3.0]])
    assert not om.segment_clear((0, 0), (20, 0), circ)  # both ends far outside, middle inside
    assert om.segment_clear((0, 3.0), (20, 3.0), circ)  # tangent: touching is allowed
    assert not om.segment_clear((0, 2.999), (20, 2.999), circ)
    assert om.segment_clear((0, 0), (5, 0), circ)  # stops short of the circle
    assert om.segment_clear((1, 1), (1, 1), np.zeros((0, 3)))


def test_corners_and_verify_polyline_flag_what_they_should():
    field = {
        "start": [0.0, 0.0],
        "goal": [20.0, 10.0],
        "static_obstacles": [{"center": [10, 0], "radius": 3}],
    }
    through = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 10.0]])
    v = om.verify_polyline(through, field)
    assert v["min_clearance"] == pytest.approx(-3.0, abs=1e-9)
    assert any("enters a static obstacle" in p for p in v["violations"])
    assert v["corners"] == 1 and v["max_turn_deg"] == pytest.approx(90.0)

    around = np.array([[0.0, 0.0], [0.0, 5.0], [20.0, 5.0], [20.0, 10.0]])
    v = om.verify_polyline(around, field)
    assert v["violations"] == []
    assert v["min_clearance"] == pytest.approx(2.0, abs=1e-9)
    assert v["corners"] == 2 and v["segments"] == 3

    short = around[:-1]  # does not reach the goal
    assert any("from the goal" in p for p in om.verify_polyline(short, field)["violations"])
    assert om.corners(np.array([[0, 0], [1, 0], [2, 0]])) == (0, 0.0)  # collinear: no corner


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="planner"):
        om.OmplConfig(planner="PRM")
    with pytest.raises(ValueError, match="time_budget_s"):
        om.OmplConfig(time_budget_s=0)
    with pytest.raises(ValueError, match="bounds"):
        om.OmplConfig(bounds=(5.0, 5.0))
    with pytest.raises(ValueError, match="seed"):
        om.OmplConfig(seed=0)


needs_ompl = pytest.mark.skipif(not om.available(), reason="ompl is not installed (pip install ompl)")

ONE_CIRCLE = {
    "start": [0.0, 0.0],
    "goal": [80.0, 10.0],
    "static_obstacles": [{"center": [40.0, 4.0], "radius": 10.0}],  # across the straight line
}


@needs_ompl
def test_rrtstar_on_one_circle_is_clear_and_near_the_shortest_path():
    res = om.plan_scenario(ONE_CIRCLE, om.OmplConfig(time_budget_s=0.5))
    assert res.success and res.status == "Exact solution"
    p = res.polyline
    assert np.array_equal(p[0], ONE_CIRCLE["start"]) and np.array_equal(p[-1], ONE_CIRCLE["goal"])
    # Every segment clear of the circle, by a distance computed here.
    c, r = np.array([40.0, 4.0]), 10.0
    assert min(_seg_point_distance(a, b, c) for a, b in zip(p[:-1], p[1:], strict=True)) >= r - 1e-9
    v = om.verify_polyline(p, ONE_CIRCLE)
    assert v["violations"] == [] and v["min_clearance"] >= -1e-9
    assert res.length == pytest.approx(float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))))
    bound = shortest_path(ONE_CIRCLE["start"], ONE_CIRCLE["goal"], ONE_CIRCLE["static_obstacles"]).length
    straight = float(np.linalg.norm(np.subtract(ONE_CIRCLE["goal"], ONE_CIRCLE["start"])))
    assert bound > straight + 0.5  # the circle really is in the way
    assert bound - 1e-6 <= res.length <= 1.10 * bound
    # Our exact validator did the motion checks, and the planner stopped at the budget.
    assert res.motion_checks > 0 and res.iterations > 0
    assert res.planning_time_s > 0  # no wall-clock bound: OMPL stops at its budget give or take the load
    assert res.first_solution_s is not None and 0 < res.first_solution_s <= res.planning_time_s


@needs_ompl
def test_rrtstar_reports_failure_when_the_goal_is_inside_a_circle():
    field = {**ONE_CIRCLE, "goal": [40.0, 5.0]}
    res = om.plan_scenario(field, om.OmplConfig(time_budget_s=0.05))
    assert not res.success and res.status != "Exact solution"
    assert res.polyline.shape == (0, 2) and math.isinf(res.length)


@needs_ompl
def test_start_outside_the_bounds_is_a_value_error():
    with pytest.raises(ValueError, match="start"):
        om.plan([-50.0, 0.0], [10.0, 10.0], [], om.OmplConfig(time_budget_s=0.05))
