"""The Python module's API: value types, numpy in and out, errors, threads."""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import uavplan
from uavplan import scenarios

from bench.tangent_graph import scenario_bound, shortest_path
from bench.verifier import arc_length, default_field_of_view, verify_mission, verify_path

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
        check_speeds=True,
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
        ({"goal": [float("nan"), 1.0]}, "goal"),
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
    # Every field of the value types defaults to the core's value.
    assert dataclasses.asdict(uavplan.Limits()) == d["limits"]
    assert dataclasses.asdict(uavplan.Aircraft()) == d["aircraft"]
    assert d["backup"] is True and d["window_request"]["backup"] is True
    assert d["hold_horizon"] == d["window_request"]["hold_horizon"] == d["scenario"]["hold_horizon"]


def test_mission_statuses_and_window_outcomes_are_the_documented_ones():
    """Each mission status the stubs list, from a mission that ends with it: arriving, holding in a
    ring it cannot leave, no safe plan when boxed in, the window budget, the time budget."""
    ring20 = [
        {"center": [20 * math.cos(a), 20 * math.sin(a)], "radius": 3.0}
        for a in np.linspace(0, 2 * math.pi, 40, endpoint=False)
    ]
    ring10 = [
        {"center": [10 * math.cos(a), 10 * math.sin(a)], "radius": 3.0}
        for a in np.linspace(0, 2 * math.pi, 40, endpoint=False)
    ]
    ends = {
        "reached_goal": uavplan.plan_mission(scenarios.figure9("code")),
        "holding": uavplan.plan_mission({"static_obstacles": ring20}),
        "no_safe_plan": uavplan.plan_mission({"static_obstacles": ring10}),
        "step_budget_exhausted": uavplan.plan_mission({**scenarios.figure9("code"), "max_steps": 2}),
        "deadline": uavplan.plan_mission(scenarios.figure10("paper"), time_budget_ms=1e-3),
    }
    for status, m in ends.items():
        assert m.status == status, (status, m.status, m.reason)
        assert m.reached_goal == (status == "reached_goal")
        assert (m.reason is None) == (status == "reached_goal")
        assert {w["outcome"] for w in m.windows} <= {"planned", "flew_previous_plan", "held", "failed"}
    # Left on a backup unless it arrived or never planned; holding leaves it on a closed lap.
    assert ends["reached_goal"].backup.segments == [] and ends["no_safe_plan"].backup.segments == []
    assert ends["holding"].backup_lap >= 3 and ends["step_budget_exhausted"].backup_lap >= 3


def test_two_threads_give_the_same_answers_as_serial():
    docs = [scenarios.paper_random(seed) for seed in (3, 5, 7, 10)]
    serial = [uavplan.plan_mission(d).control_points for d in docs]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(lambda d: uavplan.plan_mission(d).control_points, docs))
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)


# --- guidance (issue 8) ---------------------------------------------------------

GUIDANCE_MODES = ("paper", "shortest_path")
START_POLICIES = ("paper", "first_feasible")
TRAPS = uavplan.trap_scenarios("length")
WALL = next(t for t in TRAPS if t["name"].startswith("wall"))
IN_FRONT_OF_WALL = {"position": [20.0, 20.0], "velocity": [8.0, 8.0], "time": 0.0}


def wall_window(guidance):
    return uavplan.plan_window(
        IN_FRONT_OF_WALL,
        WALL["goal"],
        WALL["static_obstacles"],
        guidance=guidance,
        start_policy="first_feasible",
    )


def cost_to_go_of(r):
    """The window's objective minus its own path length (the verifier's closed form)."""
    return r.objective_value - float(np.sum(arc_length(r.control_points)))


def test_trap_scenarios_are_twelve_documents_the_verifier_reads():
    names = [t["name"] for t in TRAPS]
    assert len(TRAPS) == 12 and len(set(names)) == 12
    assert sum(n.startswith("u-trap") for n in names) == 5
    assert sum(n.startswith("wall") for n in names) == 3
    assert sum(n.startswith("dead-end") for n in names) == 3
    for t in TRAPS:
        assert t["objective"] == "length" and t["static_obstacles"]
        # a real obstacle field: the straight line start-goal is blocked, so the
        # independent shortest path is strictly longer than it
        straight = math.dist(t["start"], t["goal"])
        assert scenario_bound(t).length > straight + 1.0, t["name"]
    assert all(t["objective"] == "time" for t in uavplan.trap_scenarios("time"))


def test_shortest_path_guidance_cost_to_go_is_the_tangent_graph_distance():
    r = wall_window("shortest_path")
    assert r.status == "ok" and not r.reached_goal
    report = verify_path(
        r.control_points,
        r.start_times,
        static_obstacles=WALL["static_obstacles"],
        start=IN_FRONT_OF_WALL["position"],
        start_velocity=IN_FRONT_OF_WALL["velocity"],
        check_goal=False,
    )
    assert report.ok, report.violations
    last = r.control_points[-1, 2]
    guide = shortest_path(last, WALL["goal"], WALL["static_obstacles"])
    assert guide.found
    assert math.isclose(cost_to_go_of(r), guide.length, rel_tol=1e-6), (cost_to_go_of(r), guide.length)
    assert guide.length > math.dist(last, WALL["goal"]) + 1e-3


def test_paper_guidance_cost_to_go_is_the_straight_line():
    r = wall_window("paper")
    last = r.control_points[-1, 2]
    straight = math.dist(last, WALL["goal"])
    assert math.isclose(cost_to_go_of(r), straight, rel_tol=1e-6), (cost_to_go_of(r), straight)
    # ... which, from where the paper's window ends, underestimates the way round the wall
    assert shortest_path(last, WALL["goal"], WALL["static_obstacles"]).length > straight + 1e-3


@pytest.mark.parametrize("trap", TRAPS, ids=[t["name"] for t in TRAPS])
def test_shortest_path_guidance_flies_out_of_every_trap(trap):
    doc = {**trap, "guidance": "shortest_path", "start_policy": "first_feasible"}
    r = uavplan.plan_mission(doc)
    assert r.status == "reached_goal" and r.reached_goal, (r.status, r.reason)
    report = verify_mission(r.to_dict(), doc)
    assert report.ok, report.violations
    # no admissible path is shorter than the exact shortest path around the circles
    assert float(np.sum(arc_length(r.control_points))) >= scenario_bound(trap).length - 1e-6


def test_the_trap_set_contains_real_traps_for_paper_guidance():
    """Documents that the dead ends and U-traps trap the paper's straight-line
    cost-to-go: at least one of them is not flown out of with paper guidance
    (first_feasible). Since the turn-back rescue, paper guidance escapes the
    U-traps; it still circles in the dead ends."""
    failed = []
    pockets = [t for t in TRAPS if t["name"].startswith("dead-end")]
    pockets += [t for t in TRAPS if t["name"].startswith("u-trap")]
    for trap in pockets:
        r = uavplan.plan_mission({**trap, "guidance": "paper", "start_policy": "first_feasible"})
        if not r.reached_goal:
            failed.append((trap["name"], r.status))
            break  # one is enough; the larger ones take seconds
        assert verify_mission(r.to_dict(), trap).ok
    assert failed, "paper guidance escaped every U-trap: the trap set has no real trap"


@pytest.mark.parametrize("field", ["guidance", "start_policy"])
def test_bad_guidance_or_start_policy_names_the_field(field):
    with pytest.raises(ValueError) as e:
        window(**{field: "bogus"})
    assert isinstance(e.value, uavplan.InvalidInputError)
    assert e.value.field == field and e.value.reason
    for plan in (uavplan.plan_mission, uavplan.plan_full_knowledge):
        with pytest.raises(uavplan.InvalidInputError) as e:
            plan({**TRAPS[0], field: "bogus"})
        assert e.value.field == field


def test_defaults_report_guidance_and_start_policy():
    d = uavplan.defaults()
    assert d["guidance"] in GUIDANCE_MODES
    assert d["start_policy"] in START_POLICIES
    assert TRAPS[0]["guidance"] == d["guidance"] and TRAPS[0]["start_policy"] == d["start_policy"]
    # every allowed value is accepted
    for g in GUIDANCE_MODES:
        assert window(guidance=g).status == "ok"
    for p in START_POLICIES:
        assert window(start_policy=p).status == "ok"


# A straight channel 12 m wide between two walls of overlapping r = 3 circles (centres at y = +-9,
# every 4 m from x = 20 to 200), flown along its axis toward a goal 60 m past its end. A holding
# circle of radius R ~ 7.1 m (diameter 14.2 m) cannot lie in the 13.5 m between the walls' solid
# bands, so no plan that ends in the channel has room to hold, and the flag must be false there.
CHANNEL_WALLS = [{"center": [float(x), s * 9.0], "radius": 3.0} for x in range(20, 201, 4) for s in (1, -1)]
CHANNEL = {
    "start": [0.0, 0.0],
    "start_velocity": [12.0, 0.0],
    "goal": [260.0, 0.0],
    "static_obstacles": CHANNEL_WALLS,
}


def _s_bend() -> dict:
    """Two walls of overlapping r = 3 circles (every 4 m, x = -120..120) at y = 50 and 57, each with a
    2 m gap (one circle left out: x = 0 in the first, x = 24 in the second). The point-mass guide
    threads the gaps along the 1 m slot between the walls; an aircraft with a 5 m turn radius
    cannot turn from a gap 6 m deep into that slot, so it must stall in front of the first wall
    until the stuck detector gives that corridor up and the guide leads round a wall's end. (With
    walls half as long, windows that settle on their first feasible iterate head for a wall's end
    before the mission stalls, and nothing is rerouted.)"""

    def wall(y: float, gap_x: float) -> list[dict]:
        return [{"center": [float(x), y], "radius": 3.0} for x in range(-120, 121, 4) if x != gap_x]

    # The settings the field was built for: without backups, with a one-segment viability tail and
    # mean-speed limits. Under today's defaults the windows keep room for a backup, never commit
    # to the slot and go round a wall's end without stalling (so nothing is rerouted).
    return {
        "start": [0.0, 0.0],
        "start_velocity": [0.0, 12.0],
        "goal": [24.0, 120.0],
        "static_obstacles": wall(50.0, 0) + wall(57.0, 24),
        "guidance": "shortest_path",
        "backup": False,
        "viability_tail": 1,
        "limits": {"instantaneous_speed_limits": False},
    }


@pytest.mark.parametrize("guidance", GUIDANCE_MODES)
def test_room_to_hold_and_reroutes_are_reported(guidance):
    limits = uavplan.defaults()["limits"]
    radius = _loiter_radius(limits)
    m_ = uavplan.defaults()["segments_per_window"]

    # Window answers: the flag equals the independent check of the plan's end against the static
    # obstacles that window saw, in an open field and at every state along the channel.
    r = window(guidance=guidance)
    seen = _in_view(STATICS, np.zeros(2), default_field_of_view(limits, m_))
    assert r.to_dict()["room_to_hold"] == (r.reached_goal or _ends_with_room(r.control_points, seen, radius))
    # Flown along its axis as the paper's method does (no backups): a backup needs room to hold, so
    # with backups on the mission never enters the channel (see below).
    fov = default_field_of_view(limits, m_, backup=False)
    doc = {**CHANNEL, "guidance": guidance, "backup": False}
    mission = uavplan.plan_mission(doc)
    m = mission.to_dict()
    assert m["status"] == "reached_goal"
    ends = np.vstack([[CHANNEL["start"]], mission.control_points[:, 2]])
    starts = np.vstack(
        [[CHANNEL["start_velocity"]], 2 * (mission.control_points[:, 2] - mission.control_points[:, 1])]
    )
    flags = []
    for k, (p, v) in enumerate(zip(ends[:-1], starts[:-1], strict=True)):
        state = {"position": p.tolist(), "velocity": v.tolist(), "time": float(k)}
        w = uavplan.plan_window(state, CHANNEL["goal"], CHANNEL_WALLS, guidance=guidance, backup=False)
        seen = _in_view(CHANNEL_WALLS, p, fov)
        expected = w.reached_goal or _ends_with_room(w.control_points, seen, radius)
        assert w.to_dict()["room_to_hold"] == expected, (k, p)
        flags.append(expected)
    assert True in flags and False in flags, "the channel must give both answers"

    # Mission answers: one flag per window, false wherever the window's end (at most m * l_max ahead
    # of its start, and not behind it: no turn-round fits the channel) is deep in the channel, true
    # for the window that arrives.
    windows = m["windows"]
    assert len(windows) == len(mission.control_points)
    assert all(type(w["room_to_hold"]) is bool for w in windows)
    deep = [k for k, p in enumerate(ends[:-1]) if 20 + radius <= p[0] and p[0] + fov + radius <= 200]
    assert len(deep) >= 5
    assert not any(windows[k]["room_to_hold"] for k in deep)
    assert windows[-1]["room_to_hold"] is True

    # Reroutes: along the channel every committed segment ends closer to the goal (the guide's way
    # is the straight axis), so the stuck detector has nothing to act on.
    to_go = np.linalg.norm(ends - np.asarray(CHANNEL["goal"]), axis=1)
    assert np.all(np.diff(to_go) < 0)
    assert type(m["reroutes"]) is int and m["reroutes"] == 0
    if guidance == "shortest_path":
        # In front of the S-bend the guide's corridor is unflyable: when windows search to the
        # end, the detector must fire. At the default solve budget the mission must arrive too.
        bend = uavplan.plan_mission({**_s_bend(), "solve_budget": 10_000}).to_dict()
        assert 1 <= bend["reroutes"] <= 3, bend["status"]
        assert uavplan.plan_mission(_s_bend()).to_dict()["status"] == "reached_goal"

    # With backups the aircraft never flies deep into the channel: no backup fits between its walls
    # (a turn-round there is tighter than the limits allow), and one beyond its far end lies outside
    # the space seen until the aircraft is within the field of view of that end.
    safe = uavplan.plan_mission({**CHANNEL, "guidance": guidance})
    assert safe.status == "reached_goal", (safe.status, safe.reason)
    assert verify_mission(safe.to_dict(), CHANNEL, check_speeds=True).ok
    far = 200 - default_field_of_view(limits, m_) - limits["max_length"]
    flown = safe.sample(20)[:, 1:3]
    deep = (flown[:, 0] > 20 + limits["max_length"]) & (flown[:, 0] < far)
    assert not np.any(deep & (np.abs(flown[:, 1]) < 6.0)), "flew deep into the channel"


def _loiter_radius(limits: dict) -> float:
    """The holding circle the planner must leave room for, from its definition: the smallest R with
    R cos(l_min / 2R) >= r_turn (a quadratic Bezier between the tangents of an l_min arc of radius R
    peaks at curvature 1 / (R cos(theta / 2))), plus 5%. Solved here by plain bisection."""
    r, lmin = limits["min_turn_radius"], limits["min_length"]
    lo, hi = max(r, lmin / math.pi), r + lmin
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if mid * math.cos(lmin / (2 * mid)) >= r else (mid, hi)
    return 1.05 * hi


def _ends_with_room(cp: np.ndarray, statics: list[dict], radius: float) -> bool:
    end, heading = cp[-1][2], cp[-1][2] - cp[-1][1]
    normal = np.array([-heading[1], heading[0]]) / np.linalg.norm(heading)
    return any(
        all(
            np.linalg.norm(end + side * radius * normal - np.asarray(o["center"])) >= o["radius"] + radius
            for o in statics
        )
        for side in (1.0, -1.0)
    )


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("prefer", [True, False])
def test_room_to_hold_is_reported_truthfully_with_the_preference_on_or_off(seed, prefer):
    # Mid-mission windows in a paper field: the flag must agree with an independent check of the
    # holding circle at the plan's end against every static obstacle in view, whichever the setting.
    doc = scenarios.paper_random(seed)
    statics = doc["static_obstacles"]
    cp = uavplan.plan_mission(doc).control_points
    radius = _loiter_radius(doc["limits"])
    for k in range(2, min(6, len(cp) - 3)):
        p1, p2 = cp[k][1], cp[k][2]
        state = {"position": p2.tolist(), "velocity": (2 * (p2 - p1)).tolist(), "time": float(k + 1)}
        r = uavplan.plan_window(state, doc["goal"], statics, room_to_hold=prefer)
        report = verify_path(
            r.control_points,
            r.start_times,
            static_obstacles=statics,
            start=state["position"],
            start_velocity=state["velocity"],
            check_goal=False,
            check_start_time=False,
        )
        assert report.ok, report.violations
        fov = default_field_of_view(doc["limits"], doc["segments_per_window"], doc["backup"])
        seen = [o for o in statics if np.linalg.norm(np.asarray(o["center"]) - p2) - o["radius"] <= fov]
        holds = r.reached_goal or _ends_with_room(r.control_points, seen, radius)
        assert r.to_dict()["room_to_hold"] == holds


def test_room_to_hold_must_be_a_boolean():
    with pytest.raises(uavplan.InvalidInputError) as e:
        window(room_to_hold="yes")
    assert e.value.field == "room_to_hold"


# --- viability tail ---------------------------------------------------------------

MAX_TAIL = uavplan.defaults()["max_viability_tail"]


def _mid_mission_windows(doc: dict, count: int = 4) -> list[dict]:
    """States at the ends of committed segments 2.. of the scenario's mission (paper defaults)."""
    cp = uavplan.plan_mission(doc).control_points
    states = []
    for k in range(2, min(2 + count, len(cp) - 3)):
        p1, p2 = cp[k][1], cp[k][2]
        states.append({"position": p2.tolist(), "velocity": (2 * (p2 - p1)).tolist(), "time": float(k + 1)})
    assert states, "the mission is too short to give a mid-mission window"
    return states


def _in_view(statics: list[dict], position, fov: float) -> list[dict]:
    return [o for o in statics if np.linalg.norm(np.asarray(o["center"]) - position) - o["radius"] <= fov]


@pytest.mark.parametrize("seed", [1, 3])
@pytest.mark.parametrize("n", range(1, MAX_TAIL + 1))
def test_viability_tail_continues_the_plan_and_is_flyable_in_view(seed, n):
    doc = scenarios.paper_random(seed)
    statics = doc["static_obstacles"]
    d = uavplan.defaults()
    fov = default_field_of_view(d["limits"], d["segments_per_window"], d["backup"])
    for state in _mid_mission_windows(doc):
        r = uavplan.plan_window(state, doc["goal"], statics, viability_tail=n)
        assert not r.reached_goal  # far from the goal: the tail is not dropped for arrival
        tail = r.to_dict()["tail"]
        assert len(tail) == n
        assert len(r.segments) == d["segments_per_window"]  # the tail is not among the segments
        last = r.control_points[-1]
        tail_cp = np.asarray([s["control_points"] for s in tail], dtype=float)
        # C0 and C1 with the last planned segment (equal durations: equal parametric tangents)
        np.testing.assert_array_equal(tail_cp[0, 0], last[2])
        np.testing.assert_allclose(tail_cp[0, 1] - tail_cp[0, 0], last[2] - last[1], atol=1e-9)
        assert tail[0]["start_time"] == pytest.approx(r.segments[-1]["end_time"])
        # The plan and its tail together, densely and exactly, against every obstacle in view.
        report = verify_path(
            np.concatenate([r.control_points, tail_cp]),
            np.concatenate([r.start_times, [s["start_time"] for s in tail]]),
            static_obstacles=_in_view(statics, state["position"], fov),
            start=state["position"],
            start_velocity=state["velocity"],
            check_goal=False,
            check_start_time=False,
        )
        assert report.ok, report.violations
        assert report.n_segments == d["segments_per_window"] + n


def test_without_a_viability_tail_there_is_none():
    doc = scenarios.paper_random(1)
    state = _mid_mission_windows(doc, count=1)[0]
    default = uavplan.plan_window(state, doc["goal"], doc["static_obstacles"]).to_dict()
    assert not default["reached_goal"]
    assert len(default["tail"]) == uavplan.defaults()["viability_tail"]
    off = uavplan.plan_window(state, doc["goal"], doc["static_obstacles"], viability_tail=0)
    assert off.to_dict()["tail"] == []
    # sampling covers the planned segments only, never the tail
    on = uavplan.plan_window(state, doc["goal"], doc["static_obstacles"], viability_tail=1)
    rows = on.sample(10.0)
    assert math.isclose(rows[-1, 0], on.segments[-1]["end_time"])
    np.testing.assert_allclose(rows[-1, 1:3], on.control_points[-1, 2], atol=1e-9)


def test_a_plan_that_arrives_has_no_tail():
    # From 20 m out the window ends at the goal: nothing follows it.
    r = uavplan.plan_window(
        {"position": [80.0, 80.0], "velocity": [9.0, 9.0]}, [100.0, 100.0], viability_tail=2
    )
    assert r.reached_goal and r.to_dict()["tail"] == []


@pytest.mark.parametrize("bad", [-1, MAX_TAIL + 1, True, 1.0, "1"])
def test_viability_tail_out_of_range_names_the_field(bad):
    with pytest.raises(ValueError) as e:
        window(viability_tail=bad)
    assert isinstance(e.value, uavplan.InvalidInputError)
    assert e.value.field == "viability_tail" and e.value.reason
    for plan in (uavplan.plan_mission, uavplan.plan_full_knowledge):
        with pytest.raises(uavplan.InvalidInputError) as e:
            plan({**scenarios.figure9("code"), "viability_tail": bad})
        assert e.value.field == "viability_tail"
