import numpy as np
import pytest
from scipy.optimize import approx_fprime

from bench import verifier as v
from bench.slsqp_baseline import (
    DEFAULT_LIMITS,
    BaselineConfig,
    _obstacles,
    _Window,
    plan_mission,
)

SMALL = {
    "name": "small",
    "start": [0.0, 0.0],
    "goal": [50.0, 20.0],
    "static_obstacles": [{"center": [22.0, 9.0], "radius": 4.0}],
    "dynamic_obstacles": [{"center": [35.0, -5.0], "radius": 3.0, "velocity": [0, 4]}],
}


def check_output_shape(result, scenario):
    assert result["status"] in {"arrived", "near_goal", "no_feasible_start", "budget"}
    segs = result["segments"]
    assert segs, "no segment committed"
    for i, s in enumerate(segs):
        assert np.asarray(s["control_points"]).shape == (3, 2)
        assert s["start_time"] == pytest.approx(i * 1.0)
        assert s["end_time"] == pytest.approx(s["start_time"] + 1.0)
    for w in result["windows"]:
        assert w["wall_time_s"] > 0
        assert w["n_starts"] >= 3 and 0 <= w["n_feasible"] <= w["n_starts"]
        assert w["success"] == (w["best_start"] is not None)
    cp, _, _ = v.mission_arrays(result)
    assert np.allclose(cp[0, 0], scenario["start"])
    goal = np.asarray(scenario["goal"])
    assert result["final_distance"] == pytest.approx(np.linalg.norm(cp[-1, 2] - goal))
    return cp


def test_small_mission_runs_and_is_consistent():
    res = plan_mission(SMALL)
    cp = check_output_shape(res, SMALL)
    assert res["status"] == "arrived" and res["arrived"]
    assert res["final_distance"] < 1e-6
    rep = v.verify_mission(res, SMALL)
    # What the baseline enforces holds (C1, start, lengths, arrival) ...
    assert rep.max_c0_mismatch < 1e-9
    assert rep.max_c1_mismatch < 1e-6
    assert rep.start_error == 0.0
    assert min(rep.segment_lengths) > 10.0 - 1e-5
    assert max(rep.segment_lengths) < 15.0 + 1e-5
    # ... clearance is enforced at 21 samples only, so it may clip a little.
    assert rep.min_clearance > -0.05
    ts = np.linspace(0, 1, 21)
    pts = v.bezier_eval(cp, ts)
    c = np.asarray(SMALL["static_obstacles"][0]["center"])
    assert np.min(np.linalg.norm(pts - c, axis=-1)) - 4.0 > -1e-6
    assert rep.max_curvature < 1.0 / 5.0 * 1.2


def test_free_field_objectives_pick_their_speeds():
    # No obstacles: time flies at max length, energy near 13.39 m/s.
    lengths = {}
    for obj in ("length", "time", "energy"):
        doc = {"start": [0.0, 0.0], "goal": [80.0, 0.0], "objective": obj}
        res = plan_mission(doc)
        check_output_shape(res, doc)
        assert res["status"] == "arrived"
        cp, _, _ = v.mission_arrays(res)
        n_normal = sum(w["kind"] == "normal" for w in res["windows"])
        lengths[obj] = v.arc_length(cp)[:n_normal]
        assert np.allclose(cp[:, :, 1], 0.0, atol=1e-3)  # straight along the x axis
    assert np.allclose(lengths["time"], 15.0, atol=1e-4)
    _, vopt = v.optimal_energy_per_metre()
    assert np.allclose(lengths["energy"], vopt, atol=0.05)


def test_no_terminal_stops_near_goal():
    doc = {"start": [0.0, 0.0], "goal": [60.0, 0.0]}
    res = plan_mission(doc, BaselineConfig(terminal=False))
    check_output_shape(res, doc)
    assert res["status"] == "near_goal"
    assert res["final_distance"] <= 15.0


def test_budget_and_extra_starts():
    doc = {"start": [0.0, 0.0], "goal": [100.0, 100.0]}
    res = plan_mission(doc, BaselineConfig(max_windows=2, extra_starts=4))
    check_output_shape(res, doc)
    assert res["status"] == "budget" and len(res["segments"]) == 2
    assert all(w["n_starts"] == 7 for w in res["windows"])


@pytest.mark.parametrize("objective", ["length", "time", "energy"])
@pytest.mark.parametrize("terminal", [False, True])
def test_analytic_gradients(objective, terminal):
    static, dynamic = _obstacles(SMALL)
    win = _Window(
        np.array([1.0, 2.0]),
        np.array([4.0, 5.0]),
        2.0,
        3,
        np.array([50.0, 20.0]),
        static,
        dynamic,
        DEFAULT_LIMITS,
        objective,
        BaselineConfig(),
        terminal,
    )
    x = np.random.default_rng(1).uniform(0, 30, 12)
    _, g = win.objective_fun(x)
    gn = approx_fprime(x, lambda z: win.objective_fun(z)[0], 1e-6)
    assert np.allclose(g, gn, rtol=1e-4, atol=1e-4 * np.abs(g).max())
    val, jac = win.ineq(x)
    rows = range(0, len(val), 5)
    jn = np.array([approx_fprime(x, lambda z, i=i: win.ineq(z)[0][i], 1e-6) for i in rows])
    assert np.allclose(jac[::5], jn, atol=1e-4 * np.abs(jac).max())
    # The constraint count: 21 samples per segment (less the fixed first one)
    # for each obstacle in view, 2 length bounds and 21 turn samples each.
    n_obs = len(win.sr) + len(win.dr)
    assert len(val) == (3 * 21 - 1) * n_obs + 2 * 3 + 3 * 21
