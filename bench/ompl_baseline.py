"""Sampling-based reference: OMPL's RRT* in the plane, with the same circles (benchmark baseline).

The aircraft is a point in a 2-D ``RealVectorStateSpace`` over a bounding box
of the field (default ``[-10, 110]^2``); turn radius, speed and segment
timing are ignored. A state is valid when it is outside every static circle
(a point on a circle's boundary is allowed, as in the verifier). Motions are
straight segments and the motion validator is exact: a segment is valid when
its closest point to every centre is at least the radius away (projection of
the centre onto the segment, clamped to its end points), so nothing is missed
between samples. The planner is RRT* (``ompl.geometric.RRTstar``, OMPL's
default range, goal bias and rewiring) minimising path length, stopped by a
fixed wall-clock budget. It is an anytime planner: it keeps improving its best
path until the budget runs out, so the planning time is the budget; the time
of its first solution is recorded as well. The result is a polyline with
corners (infinite curvature), not flyable as it is by an aircraft with a
minimum turn radius.

OMPL's global seed (``ompl.util.RNG.setSeed``) is set once per process, before
the first planner is made (OMPL ignores later changes for determinism and
logs an error). With a time budget the number of iterations, and so the path,
still depends on the speed of the machine.

``pip install ompl`` (PyPI wheels, OMPL >= 2.0, nanobind bindings) provides the
module; it is in the ``test`` extra. This module imports it lazily, so the
rest of ``bench`` works without it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.tangent_graph import circles_from_scenario
from bench.verifier import Tolerances, verify_path

__all__ = [
    "OmplConfig",
    "OmplResult",
    "available",
    "corners",
    "plan",
    "plan_scenario",
    "polyline_as_bezier",
    "segment_clear",
    "verify_polyline",
]

PLANNERS = ("RRTstar", "BITstar", "InformedRRTstar")
_SEEDED: list[int] = []  # the global seed set in this process, if any


def available() -> bool:
    """Whether the ``ompl`` Python bindings can be imported."""
    try:
        import ompl.base  # noqa: F401
        import ompl.geometric  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class OmplConfig:
    """Knobs of the baseline."""

    planner: str = "RRTstar"  # one of PLANNERS
    time_budget_s: float = 1.0
    bounds: tuple[float, float] = (-10.0, 110.0)  # the same box in x and y
    seed: int = 1  # OMPL's global seed, set once per process (must be > 0)
    range_m: float | None = None  # RRT*'s extension length; None = OMPL's default

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {PLANNERS}, got {self.planner!r}")
        if not (self.time_budget_s > 0 and math.isfinite(self.time_budget_s)):
            raise ValueError(f"time_budget_s must be positive and finite, got {self.time_budget_s!r}")
        lo, hi = self.bounds
        if not lo < hi:
            raise ValueError(f"bounds must be (low, high) with low < high, got {self.bounds!r}")
        if int(self.seed) <= 0:
            raise ValueError(f"seed must be a positive integer, got {self.seed!r}")


@dataclass
class OmplResult:
    """One OMPL query. ``polyline`` is empty unless ``success`` (an exact solution)."""

    success: bool
    status: str
    polyline: np.ndarray  # (K, 2), start first, goal last
    length: float  # sum of the polyline's segment lengths; inf without a solution
    planning_time_s: float  # wall time of solve()
    first_solution_s: float | None  # wall time until the first exact solution
    iterations: int
    motion_checks: int
    planner: str


def segment_clear(a: Sequence[float], b: Sequence[float], circles: np.ndarray) -> bool:
    """Whether the straight segment ``a -> b`` stays outside (or on) every circle ``[cx, cy, r]``."""
    if len(circles) == 0:
        return True
    ax, ay = float(a[0]), float(a[1])
    dx, dy = float(b[0]) - ax, float(b[1]) - ay
    ex = circles[:, 0] - ax
    ey = circles[:, 1] - ay
    dd = dx * dx + dy * dy
    t = (ex * dx + ey * dy) / dd if dd > 0 else np.zeros(len(circles))
    t = np.clip(t, 0.0, 1.0)
    px = t * dx - ex
    py = t * dy - ey
    return bool(np.all(px * px + py * py >= circles[:, 2] ** 2))


def _seed_once(seed: int) -> None:
    from ompl import util as ou

    if not _SEEDED:
        ou.RNG.setSeed(int(seed))
        _SEEDED.append(int(seed))


def plan(
    start: Sequence[float],
    goal: Sequence[float],
    circles: Any,
    config: OmplConfig | None = None,
) -> OmplResult:
    """Plan a shortest polyline from ``start`` to ``goal`` around static circles with OMPL.

    ``circles``: ``(n, 3)`` array ``[cx, cy, r]`` or scenario obstacle dicts.
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    cfg = config or OmplConfig()
    circ = np.ascontiguousarray(circles_from_scenario(circles), dtype=float)
    s = np.asarray(start, float).reshape(2)
    g = np.asarray(goal, float).reshape(2)
    lo, hi = (float(x) for x in cfg.bounds)
    for name, p in (("start", s), ("goal", g)):
        if not (np.all(np.isfinite(p)) and np.all(p >= lo) and np.all(p <= hi)):
            raise ValueError(f"{name} {p.tolist()} is outside the bounds {cfg.bounds}")
    _seed_once(cfg.seed)
    ou.setLogLevel(ou.LOG_WARN)

    r2 = circ[:, 2] ** 2
    cx, cy = circ[:, 0].copy(), circ[:, 1].copy()

    def valid(state: Any) -> bool:
        x, y = state[0], state[1]
        return bool(np.all((cx - x) ** 2 + (cy - y) ** 2 >= r2))

    class _ExactSegmentValidator(ob.MotionValidator):
        def __init__(self, si: Any) -> None:
            super().__init__(si)
            self.count = 0

        def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 - OMPL's name
            self.count += 1
            return segment_clear((s1[0], s1[1]), (s2[0], s2[1]), circ)

    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(lo)
    bounds.setHigh(hi)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(valid)
    mv = _ExactSegmentValidator(si)
    si.setMotionValidator(mv)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    st = si.allocState()
    st[0], st[1] = float(s[0]), float(s[1])
    gs = si.allocState()
    gs[0], gs[1] = float(g[0]), float(g[1])
    pdef.setStartAndGoalStates(st, gs)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = getattr(og, cfg.planner)(si)
    if cfg.range_m is not None and hasattr(planner, "setRange"):
        planner.setRange(float(cfg.range_m))
    planner.setProblemDefinition(pdef)
    planner.setup()

    first: list[float] = []
    began = time.perf_counter()

    def watch() -> bool:  # never stops the planner; notes when its best cost first becomes finite
        if not first and math.isfinite(planner.bestCost().value()):
            first.append(time.perf_counter() - began)
        return False

    ptc = ob.plannerOrTerminationCondition(
        ob.timedPlannerTerminationCondition(float(cfg.time_budget_s)), ob.PlannerTerminationCondition(watch)
    )
    status = planner.solve(ptc)
    wall = time.perf_counter() - began
    success = bool(pdef.hasExactSolution())
    if success:
        path = pdef.getSolutionPath()
        poly = np.array([[p[0], p[1]] for p in path.getStates()], dtype=float).reshape(-1, 2)
        length = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
    else:
        poly = np.zeros((0, 2))
        length = math.inf
    iterations = int(planner.numIterations())
    return OmplResult(
        success=success,
        status=str(status),
        polyline=poly,
        length=length,
        planning_time_s=wall,
        first_solution_s=first[0] if first else None,
        iterations=iterations,
        motion_checks=mv.count,
        planner=cfg.planner,
    )


def plan_scenario(doc: Mapping[str, Any], config: OmplConfig | None = None) -> OmplResult:
    """:func:`plan` for a scenario document's start, goal and static obstacles."""
    return plan(doc["start"], doc["goal"], doc.get("static_obstacles", []), config)


# ---------------------------------------------------------------------------
# Checking the polylines with the independent verifier
# ---------------------------------------------------------------------------


def polyline_as_bezier(points: Any) -> np.ndarray:
    """The segments of a polyline as straight quadratic Beziers ``(P0, (P0 + P2) / 2, P2)``, (n, 3, 2)."""
    p = np.asarray(points, float).reshape(-1, 2)
    if len(p) < 2:
        raise ValueError("a polyline needs at least two points")
    a, b = p[:-1], p[1:]
    return np.stack([a, 0.5 * (a + b), b], axis=1)


def corners(points: Any, tol_rad: float = 1e-6) -> tuple[int, float]:
    """Interior vertices where the polyline turns by more than ``tol_rad``, and the largest turn (rad).

    Each such corner has infinite curvature, so it breaks any minimum turn radius.
    """
    p = np.asarray(points, float).reshape(-1, 2)
    if len(p) < 3:
        return 0, 0.0
    u = np.diff(p, axis=0)
    a, b = u[:-1], u[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("ij,ij->i", a, b)
    turn = np.abs(np.arctan2(cross, dot))
    return int(np.sum(turn > tol_rad)), float(turn.max())


def verify_polyline(points: Any, scenario: Mapping[str, Any]) -> dict[str, Any]:
    """Clearance, start and arrival of a polyline under :func:`bench.verifier.verify_path`.

    The segments go to the verifier as straight quadratic Beziers, so its exact
    closest approach (and dense samples) give the segment-circle distances.
    Only clearance, C0 continuity, start and goal are judged: a polyline has
    no timing, and its turn-radius breaks are the corners (:func:`corners`).
    """
    cp = polyline_as_bezier(points)
    field = {k: scenario[k] for k in ("start", "goal", "static_obstacles") if k in scenario}
    rep = verify_path(cp, None, field, dynamic_obstacles=[], check_goal=True)
    tol = Tolerances()
    problems = []
    if rep.min_clearance_static < tol.clearance:
        problems.append(f"enters a static obstacle by {-rep.min_clearance_static:.3e} m")
    if rep.start_error > tol.start:
        problems.append(f"starts {rep.start_error:.3e} m from the start")
    if not rep.arrival_error <= tol.goal:
        problems.append(f"ends {rep.arrival_error:.3e} m from the goal")
    if rep.max_c0_mismatch > tol.continuity:
        problems.append(f"C0 break {rep.max_c0_mismatch:.3e} m")
    n_corners, max_turn = corners(points)
    return {
        "min_clearance": rep.min_clearance_static,
        "start_error": rep.start_error,
        "arrival_error": rep.arrival_error,
        "segments": len(cp),
        "corners": n_corners,
        "max_turn_deg": math.degrees(max_turn),
        "violations": problems,
    }
