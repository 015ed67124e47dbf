import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from bench import verifier as v

PAPER_T = np.linspace(0.0, 1.0, 21)


def straight(p0, p2):
    p0, p2 = np.asarray(p0, float), np.asarray(p2, float)
    return np.array([p0, 0.5 * (p0 + p2), p2])


def diagonal(n=10, goal=(100.0, 100.0)):
    pts = np.linspace(0.0, 1.0, n + 1)[:, None] * np.asarray(goal)
    return np.stack([pts[:-1], 0.5 * (pts[:-1] + pts[1:]), pts[1:]], axis=1)


def brute_min_dist(cp, c, n=20001):
    """Brute-force min over t of |B(t) - c|: dense samples, then a bounded
    refinement around every local minimum of the samples."""
    ts = np.linspace(0.0, 1.0, n)
    pts = v.bezier_eval(cp[None], ts)[0]
    d = np.linalg.norm(pts - c, axis=1)

    # Refine the squared distance: it is smooth where the distance itself has
    # a kink (a curve through the centre), so the bounded search converges.
    def f(t):
        return float(np.sum((v.bezier_eval(cp[None], [t])[0, 0] - c) ** 2))

    padded = np.concatenate([[np.inf], d, [np.inf]])
    local = np.nonzero((padded[1:-1] <= padded[:-2]) & (padded[1:-1] <= padded[2:]))[0]
    best = float(d.min())
    for k in local[:10]:
        lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, n - 1)]
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        best = min(best, float(np.sqrt(max(res.fun, 0.0))))
        # Two nested dense grids as well: resolution ~1e-11 in t, whatever
        # the bounded search did.
        for _ in range(2):
            fine = np.linspace(lo, hi, 2001)
            dist = np.linalg.norm(v.bezier_eval(cp[None], fine)[0] - c, axis=1)
            j = int(np.argmin(dist))
            best = min(best, float(dist[j]))
            lo, hi = fine[max(j - 1, 0)], fine[min(j + 1, 2000)]
    return best


# --- clearance -------------------------------------------------------------


def test_catches_straight_clip_between_paper_samples():
    # 15 m segment, 21 samples 0.75 m apart. A circle of radius 4 whose centre
    # sits midway between two samples, 3.99 m from the line: the samples clear
    # it by ~7.6 mm, the curve enters it by 1 cm.
    cp = straight((0, 0), (15, 0))[None]
    centre = np.array([7.875, 3.99])
    r = 4.0
    samples = v.bezier_eval(cp, PAPER_T)[0]
    assert np.min(np.linalg.norm(samples - centre, axis=1)) - r > 0.005
    scen = {"static_obstacles": [{"center": centre.tolist(), "radius": r}]}
    for n in (21, 200):
        rep = v.verify_path(cp, None, scen, samples_per_segment=n, check_goal=False)
        assert rep.min_clearance == pytest.approx(-0.01, abs=1e-9)
        assert rep.worst_static["t"] == pytest.approx(0.525)
        assert rep.min_speed == pytest.approx(15.0)
        assert rep.max_speed == pytest.approx(15.0)
        assert not rep.ok
        assert any("static obstacle 0" in s for s in rep.violations)


def test_catches_curved_clip_between_paper_samples():
    cp = np.array([[0.0, 0.0], [7.0, 2.0], [14.0, 6.0]])
    t_star = 0.525  # midway between samples 0.50 and 0.55
    p = v.bezier_eval(cp[None], [t_star])[0, 0]
    tangent = 2 * ((1 - t_star) * (cp[1] - cp[0]) + t_star * (cp[2] - cp[1]))
    normal = np.array([tangent[1], -tangent[0]]) / np.linalg.norm(tangent)
    centre = p + 4.0 * normal  # convex side of the bend
    d = brute_min_dist(cp, centre)
    r = d + 0.01
    samples = v.bezier_eval(cp[None], PAPER_T)[0]
    assert np.min(np.linalg.norm(samples - centre, axis=1)) > r  # 21 samples miss it
    scen = {"static_obstacles": [{"center": centre.tolist(), "radius": r}]}
    rep = v.verify_path(cp[None], None, scen, check_goal=False)
    assert rep.min_clearance == pytest.approx(-0.01, abs=1e-9)
    assert not rep.ok


def test_catches_moving_clip_between_samples():
    # Straight 15 m segment flown in 1 s along +x; a circle flying head-on at
    # 2 m/s, 3.99 m to the side, is abeam at t = 0.525, between two samples.
    cp = straight((0, 0), (15, 0))[None]
    vel = np.array([-2.0, 0.0])
    centre0 = np.array([7.875, 3.99]) - vel * 0.525
    r = 4.0
    ts = PAPER_T
    samples = v.bezier_eval(cp, ts)[0]
    cen = centre0 + vel * ts[:, None]
    assert np.min(np.linalg.norm(samples - cen, axis=1)) > r
    scen = {"dynamic_obstacles": [{"center": centre0.tolist(), "radius": r, "velocity": vel.tolist()}]}
    rep = v.verify_path(cp, [0.0], scen, samples_per_segment=21, check_goal=False)
    assert rep.min_clearance_dynamic == pytest.approx(-0.01, abs=1e-9)
    assert rep.worst_dynamic["time"] == pytest.approx(0.525)
    assert not rep.ok
    assert any("dynamic obstacle 0" in s for s in rep.violations)


def test_dynamic_uses_mission_time():
    # Same obstacle, but the segment is flown 10 s later: it is long gone.
    cp = straight((0, 0), (15, 0))[None]
    scen = {"dynamic_obstacles": [{"center": [7.5, 3.0], "radius": 4.0, "velocity": [0, -5]}]}
    early = v.verify_path(cp, [0.0], scen, check_goal=False, check_start_time=False)
    late = v.verify_path(cp, [10.0], scen, check_goal=False, check_start_time=False)
    assert early.min_clearance_dynamic < 0
    assert late.min_clearance_dynamic > 40


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    st.lists(st.floats(-20, 20), min_size=8, max_size=8),
)
def test_exact_closest_approach_matches_brute_force(vals):
    cp = np.array(vals[:6]).reshape(3, 2)
    c = np.array(vals[6:])
    d, t = v.closest_approach_static(cp[None], c)
    bf = brute_min_dist(cp, c)
    assert d[0] <= bf + 1e-9
    assert d[0] == pytest.approx(bf, abs=1e-7)
    assert np.linalg.norm(v.bezier_eval(cp[None], t)[0, 0] - c) == pytest.approx(d[0])


def test_exact_closest_approach_degenerate_curves():
    c = np.array([3.0, 4.0])
    cases = [
        straight((0, 0), (10, 0)),  # straight: cubic degenerates to linear
        np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0]]),  # P1 = P0
        np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]]),  # cusp: out and back
        np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]),  # a point
        np.array([[3.0, 0.0], [3.0, 4.0 + 1e-9], [3.0, 8.0]]),  # through c
    ]
    for cp in cases:
        d, _ = v.closest_approach_static(cp[None], c)
        assert d[0] == pytest.approx(brute_min_dist(cp, c), abs=1e-7)


def test_relative_moving_bezier_is_exact():
    rng = np.random.default_rng(5)
    for _ in range(50):
        cp = rng.uniform(-20, 20, (1, 3, 2))
        s, dur = rng.uniform(0, 20), rng.uniform(0.5, 2.0)
        c0, vel = rng.uniform(-20, 20, 2), rng.uniform(-8, 8, 2)
        rel = v.relative_moving_bezier(cp, [s], [dur], c0, vel)
        ts = np.linspace(0, 1, 101)
        direct = v.bezier_eval(cp, ts)[0] - (c0 + vel * (s + ts[:, None] * dur))
        assert np.max(np.abs(v.bezier_eval(rel, ts)[0] - direct)) < 1e-12
        d, _ = v.closest_approach_moving(cp, [s], [dur], c0, vel)
        brute = np.linalg.norm(
            v.bezier_eval(cp, np.linspace(0, 1, 20001))[0]
            - (c0 + vel * (s + np.linspace(0, 1, 20001)[:, None] * dur)),
            axis=1,
        ).min()
        assert d[0] <= brute + 1e-12
        assert d[0] == pytest.approx(brute, abs=1e-6)


# --- curvature, length, continuity ------------------------------------------


def test_curvature_exact_and_violation():
    cp = np.array([[[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]]])
    k, t = v.max_curvature_exact(cp)
    expect = 36.0 / (2.0 * math.sqrt(18.0) ** 3)  # at t = 0.5, |w| = sqrt(18)
    assert k[0] == pytest.approx(expect, rel=1e-12)
    assert t[0] == pytest.approx(0.5)
    dense = v.curvature(cp, np.linspace(0, 1, 100001))
    assert dense.max() <= k[0] * (1 + 1e-12)
    assert dense.max() == pytest.approx(k[0], rel=1e-8)
    rep = v.verify_path(cp, None, {}, check_goal=False)
    assert rep.max_curvature == pytest.approx(expect)
    assert any("turn radius" in s for s in rep.violations)
    # With a 4 m limit the same curve is fine (radius 4.24 m).
    rep = v.verify_path(cp, None, {"limits": {"min_turn_radius": 4.0}}, check_goal=False)
    assert not any("turn radius" in s for s in rep.violations)


def test_curvature_max_between_samples_is_found():
    # A sharp bend whose minimum |w| lies between the dense samples.
    cp = np.array([[[0.0, 0.0], [5.0, 0.3], [5.5, 8.0]]])
    k_exact, _ = v.max_curvature_exact(cp)
    k_21 = v.curvature(cp, PAPER_T).max()
    assert k_exact[0] > k_21
    rep = v.verify_path(cp, None, {}, samples_per_segment=21, check_goal=False)
    assert rep.max_curvature == pytest.approx(k_exact[0])


def test_cusp_is_infinite_curvature():
    cp = np.array([[[0.0, 0.0], [10.0, 0.0], [5.0, 0.0]]])
    k, _ = v.max_curvature_exact(cp)
    assert math.isinf(k[0])
    straight_cp = straight((0, 0), (12, 0))[None]
    assert v.max_curvature_exact(straight_cp)[0][0] == 0.0


def test_length_violations():
    for length, bad in ((9.0, True), (10.0, False), (12.0, False), (15.0, False)):
        cp = straight((0, 0), (length, 0))[None]
        rep = v.verify_path(cp, None, {}, check_goal=False)
        assert any("arc length" in s for s in rep.violations) == bad, length
    cp = straight((0, 0), (15.01, 0))[None]
    assert not v.verify_path(cp, None, {}, check_goal=False).ok


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(-20, 20), min_size=6, max_size=6))
def test_arc_length_closed_form_matches_quadrature(vals):
    cp = np.array(vals).reshape(1, 3, 2)
    closed = v.arc_length(cp)[0]
    quad = v._arc_length_quad(cp)[0]
    ts = np.linspace(0, 1, 200001)
    poly = np.sum(np.linalg.norm(np.diff(v.bezier_eval(cp, ts)[0], axis=0), axis=1))
    assert closed == pytest.approx(quad, rel=1e-9, abs=1e-9)
    assert closed == pytest.approx(poly, rel=1e-6, abs=1e-6)


def test_c1_and_c0_violations():
    good = diagonal(10)
    rep = v.verify_path(good, None, {"start": [0, 0], "goal": [100, 100]})
    assert rep.ok, rep.violations
    kinked = good.copy()
    kinked[3, 1] += np.array([0.5, -0.5])  # P1 moved: C1 break at 2|3
    rep = v.verify_path(kinked, None, {"start": [0, 0], "goal": [100, 100]})
    assert rep.max_c1_mismatch == pytest.approx(math.sqrt(0.5))
    assert any("C1 break" in s and "2, 3" in s for s in rep.violations)
    broken = good.copy()
    broken[5:] += np.array([0.0, 1e-3])
    rep = v.verify_path(broken, None, {"start": [0, 0], "goal": [100, 100]})
    assert any("C0 break" in s for s in rep.violations)


def test_start_goal_and_time_checks():
    cp = diagonal(10)
    scen = {"start": [0, 0], "goal": [100, 100]}
    assert v.verify_path(cp, None, scen).ok
    rep = v.verify_path(cp, None, {"start": [1, 0], "goal": [100, 100]})
    assert any("starts" in s for s in rep.violations)
    rep = v.verify_path(cp[:-1], None, scen)
    assert rep.arrival_error == pytest.approx(math.hypot(10, 10))
    assert any("from the goal" in s for s in rep.violations)
    times = np.arange(10.0)
    times[4:] += 0.5
    rep = v.verify_path(cp, times, scen)
    assert any("time gap" in s for s in rep.violations)
    assert v.verify_path(cp, None, dict(scen, start_velocity=[10.0, 10.0])).ok
    rep = v.verify_path(cp, None, dict(scen, start_velocity=[12.0, 12.0]))
    assert rep.start_velocity_error == pytest.approx(math.hypot(2.0, 2.0))
    assert not rep.ok


def test_verify_mission_format():
    cp = diagonal(10)
    result = {
        "segments": [
            {"control_points": seg.tolist(), "start_time": i, "end_time": i + 1.0} for i, seg in enumerate(cp)
        ]
    }
    scen = {
        "start": [0, 0],
        "goal": [100, 100],
        "static_obstacles": [{"center": [10, 90], "radius": 4}],
        "dynamic_obstacles": [
            {"center": [75, 25], "radius": 10, "velocity": [-5, 5]},
            {"center": [25, 75], "radius": 10, "velocity": [5, -5]},
        ],
    }
    rep = v.verify_mission(result, scen)
    assert rep.n_segments == 10
    assert rep.end_time == 10.0
    # 14.14 m/s along the diagonal meets the +-5 m/s obstacles at (50, 50).
    assert rep.min_clearance_dynamic < 0
    assert not rep.ok
    d = rep.to_dict()
    assert d["ok"] is False and len(d["segment_lengths"]) == 10
    assert "violation" in rep.summary()


# --- metrics -------------------------------------------------------------------


def test_energy_model_constants():
    ac = v.Aircraft()
    assert ac.k_p == pytest.approx(0.01225)
    assert ac.k_i == pytest.approx(144.358, rel=1e-4)
    de, vopt = v.optimal_energy_per_metre()
    assert de == pytest.approx(3.540, abs=5e-4)
    assert vopt == pytest.approx(13.39, abs=5e-3)
    # eta is continuous at 10 m/s and reaches zero at 20 m/s.
    assert v.efficiency(10.0) == pytest.approx(v.efficiency(10.0 + 1e-9), abs=1e-8)
    assert v.efficiency(20.0 - 1e-9) == pytest.approx(0.0, abs=1e-8)


def test_metrics_uniform_speed_closed_form():
    for speed in (10.5, 13.39, 15.0):
        cp = straight((0, 0), (speed, 0))[None]
        m = v.metrics(cp)
        expect = speed * float(v.drag(speed) / v.efficiency(speed))
        assert m["energy"] == pytest.approx(expect, rel=1e-9)
        assert m["length"] == pytest.approx(speed)
        assert m["time"] == 1.0


def test_metrics_table1_diagonal():
    # The straight diagonal in 14 s at 10.1 m/s (findings: 621.6 J).
    m = v.metrics(diagonal(14))
    assert m["length"] == pytest.approx(141.4214, abs=1e-4)
    assert m["time"] == 14.0
    assert m["energy"] == pytest.approx(621.6, abs=0.1)


def test_metrics_nonuniform_speed_against_fine_sum():
    cp = np.array([[[0.0, 0.0], [3.0, 1.0], [12.0, 2.0]]])  # speed varies
    e = v.segment_energy(cp)[0]
    ts = (np.arange(400000) + 0.5) / 400000
    w = (1 - ts)[:, None] * (cp[0, 1] - cp[0, 0]) + ts[:, None] * (cp[0, 2] - cp[0, 1])
    sp = 2 * np.linalg.norm(w, axis=1)
    midpoint = np.mean(v.drag(sp) / v.efficiency(sp) * sp)
    assert e == pytest.approx(midpoint, rel=1e-6)


# --- instantaneous speed, sensed disk, holding patterns ------------------------


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(-20, 20), min_size=6, max_size=6), st.floats(0.25, 4.0))
def test_exact_speed_range_matches_dense_samples(vals, duration):
    cp = np.array(vals).reshape(1, 3, 2)
    slowest, fastest = v.speed_range_exact(cp, duration)
    ts = np.linspace(0.0, 1.0, 200001)
    w = (1 - ts)[:, None] * (cp[0, 1] - cp[0, 0]) + ts[:, None] * (cp[0, 2] - cp[0, 1])
    dense = 2.0 * np.linalg.norm(w, axis=1) / duration
    # The samples are 5e-6 apart in t, over which the speed changes by at most 2 |b - a| / T per unit t.
    gap = 2.0 * np.linalg.norm((cp[0, 2] - cp[0, 1]) - (cp[0, 1] - cp[0, 0])) / duration * 5e-6
    assert dense.min() - gap - 1e-9 <= slowest[0] <= dense.min() + 1e-12
    assert fastest[0] == pytest.approx(dense.max(), rel=1e-12)


def test_instantaneous_speeds_are_checked_only_when_asked():
    # 12 m of arc in 1 s, but its first leg is short: it starts at 4 m/s and ends at 20 m/s.
    cp = np.array([[[0.0, 0.0], [2.0, 0.0], [12.0, 0.0]]])
    assert v.arc_length(cp)[0] == pytest.approx(12.0)
    plain = v.verify_path(cp, None, {}, check_goal=False)
    assert plain.ok, plain.violations
    assert plain.min_speed == pytest.approx(4.0) and plain.max_speed == pytest.approx(20.0)
    rep = v.verify_path(cp, None, {}, check_goal=False, check_speeds=True)
    assert any("slows to 4" in s for s in rep.violations), rep.violations
    assert any("speeds up to 20" in s for s in rep.violations), rep.violations
    # The uniform 12 m/s segment passes, and so does the same one flown in 1.2 s at 10 m/s.
    assert v.verify_path(straight((0, 0), (12, 0))[None], None, {}, check_goal=False, check_speeds=True).ok
    slow = v.verify_path(
        straight((0, 0), (12, 0))[None],
        None,
        {"limits": {"segment_time": 1.2, "min_length": 12.0, "max_length": 18.0}},
        check_goal=False,
        check_speeds=True,
    )
    assert slow.ok, slow.violations


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(-20, 20), min_size=8, max_size=8))
def test_farthest_point_matches_brute_force(vals):
    cp = np.array(vals[:6]).reshape(3, 2)
    c = np.array(vals[6:])
    d, t = v.farthest_from(cp[None], c)
    dense = np.linalg.norm(v.bezier_eval(cp[None], np.linspace(0, 1, 200001))[0] - c, axis=1).max()
    assert d[0] >= dense - 1e-9
    assert d[0] == pytest.approx(dense, abs=1e-7)
    assert np.linalg.norm(v.bezier_eval(cp[None], t)[0, 0] - c) == pytest.approx(d[0])


def test_a_path_that_leaves_the_sensed_disk_is_caught():
    # A bend whose control points leave a 10 m disk although its ends do not: the curve bulges
    # out to 9.5 m from the centre (inside), then one further 1 m out (outside).
    cp = np.array([[[-8.0, 0.0], [0.0, 19.0], [8.0, 0.0]]])
    reach = float(v.bezier_eval(cp, [0.5])[0, 0, 1])
    assert reach == pytest.approx(9.5)
    inside = v.verify_path(cp, None, {}, check_goal=False, sensed=((0.0, 0.0), 10.0))
    assert not any("sensed" in s for s in inside.violations)
    assert inside.farthest_from_sensed_centre == pytest.approx(9.5)
    outside = v.verify_path(cp, None, {}, check_goal=False, sensed=((0.0, -1.0), 10.0))
    assert any("leaves the sensed disk by 5.000e-01" in s for s in outside.violations), outside.violations


@pytest.mark.parametrize(
    "limits",
    [
        {},
        {"instantaneous_speed_limits": True},
        {"min_turn_radius": 12.0},
        {"segment_time": 2.0, "min_length": 20.0, "max_length": 26.0, "instantaneous_speed_limits": True},
    ],
)
def test_the_smallest_holding_pattern_closes_and_meets_the_limits(limits):
    sides, leg, extent = v.smallest_holding_pattern(limits)
    lap = v.holding_lap(leg, sides, start=(3.0, 4.0))
    # Closed: it ends where it began, with the velocity it began with, so it repeats.
    np.testing.assert_allclose(lap[-1, 2], lap[0, 0], atol=1e-9)
    np.testing.assert_allclose(lap[-1, 2] - lap[-1, 1], lap[0, 1] - lap[0, 0], atol=1e-9)
    twice = np.concatenate([lap, lap])
    speeds = bool(limits.get("instantaneous_speed_limits"))
    rep = v.verify_path(twice, None, {"limits": limits}, check_goal=False, check_speeds=speeds)
    assert rep.ok, rep.violations
    centre = lap[:, 0].mean(axis=0)
    assert rep.farthest_from_sensed_centre is None
    assert v.farthest_from(lap, centre)[0].max() == pytest.approx(extent)
    # Each N is taken at its least leg: 1% shorter breaks a limit.
    short = v.holding_lap(0.99 * leg, sides)
    assert not v.verify_path(short, None, {"limits": limits}, check_goal=False, check_speeds=speeds).ok
    lim = {**v.DEFAULT_LIMITS, **limits}
    assert v.default_field_of_view(limits, 3) == pytest.approx(3 * lim["max_length"] + 2 * extent)
    assert v.default_field_of_view(limits, 3, backup=False) == 3 * lim["max_length"]


def test_no_holding_pattern_when_the_limits_admit_none():
    # Segments of at most 15 m at a 60 m turn radius: even 24 sides turn too sharply (a lap of
    # 24 such segments is at most 360 m round, and a 60 m circle is 377 m).
    limits = {"min_turn_radius": 60.0}
    assert v.smallest_holding_pattern(limits) is None
    assert v.default_field_of_view(limits, 3) == 3 * 15.0
