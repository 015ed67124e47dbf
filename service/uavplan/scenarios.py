"""Seeded scenario generators (pure Python + numpy).

Every generator returns a scenario document, a plain ``dict`` that is JSON
serialisable, with the project's fixed field names: ``name``, ``start``,
``goal``, ``static_obstacles`` (``center``, ``radius``), ``dynamic_obstacles``
(``center`` at mission time 0, ``radius``, ``velocity``), ``limits``
(``segment_time``, ``min_length``, ``max_length``, ``min_turn_radius``),
``segments_per_window`` and ``objective``. All fields are written out, with
the paper's defaults where the paper gives nothing else. ``start_velocity`` is
omitted (the paper gives none).

Randomness comes only from ``numpy.random.default_rng(seed)``, so a seed gives
the same document on every machine and numpy version that keeps the PCG64
stream stable.

This module is part of the installed ``uavplan`` package but imports only the
standard library and numpy (never ``uavplan._core``).
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_LIMITS",
    "corridor_exists",
    "default_scenario",
    "dense",
    "figure9",
    "figure10",
    "paper_random",
    "with_defaults",
    "write_scenarios",
]

DEFAULT_LIMITS: dict[str, float] = {
    "segment_time": 1.0,
    "min_length": 10.0,
    "max_length": 15.0,
    "min_turn_radius": 5.0,
}
DEFAULT_SEGMENTS_PER_WINDOW = 3
OBJECTIVES = ("length", "time", "energy")
START = (0.0, 0.0)
GOAL = (100.0, 100.0)

#: The paper's figures 9 and 10 say a single static obstacle is present but does
#: not affect the path, without giving it. We put it far off the start-goal
#: diagonal (56.6 m from the line y = x) and clear of the moving obstacles.
IRRELEVANT_STATIC = {"center": [10.0, 90.0], "radius": 4.0}


def with_defaults(doc: dict[str, Any]) -> dict[str, Any]:
    """A copy of a scenario document with every omitted field at its default."""
    out = {
        "name": doc.get("name", "scenario"),
        "start": [float(x) for x in doc.get("start", START)],
        "goal": [float(x) for x in doc.get("goal", GOAL)],
        "static_obstacles": [
            {"center": [float(x) for x in o["center"]], "radius": float(o["radius"])}
            for o in doc.get("static_obstacles", [])
        ],
        "dynamic_obstacles": [
            {
                "center": [float(x) for x in o["center"]],
                "radius": float(o["radius"]),
                "velocity": [float(x) for x in o.get("velocity", (0.0, 0.0))],
            }
            for o in doc.get("dynamic_obstacles", [])
        ],
        "limits": {**DEFAULT_LIMITS, **dict(doc.get("limits") or {})},
        "segments_per_window": int(doc.get("segments_per_window", DEFAULT_SEGMENTS_PER_WINDOW)),
        "objective": doc.get("objective", "length"),
    }
    if doc.get("start_velocity") is not None:
        out["start_velocity"] = [float(x) for x in doc["start_velocity"]]
    return out


def _doc(
    name: str,
    static: list[dict[str, Any]],
    dynamic: list[dict[str, Any]],
    objective: str,
) -> dict[str, Any]:
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    return with_defaults(
        {
            "name": name,
            "start": list(START),
            "goal": list(GOAL),
            "static_obstacles": static,
            "dynamic_obstacles": dynamic,
            "objective": objective,
        }
    )


def _name(stem: str, objective: str) -> str:
    return stem if objective == "length" else f"{stem}-{objective}"


def _random_circles(
    rng: np.random.Generator,
    n: int,
    r_lo: float,
    r_hi: float,
    keep_clear: float,
    lo: float = 5.0,
    hi: float = 95.0,
) -> list[dict[str, Any]]:
    """``n`` circles, centres uniform in ``[lo, hi]^2``, radii uniform in
    ``[r_lo, r_hi]``; a circle whose edge comes within ``keep_clear`` of the
    start or the goal is redrawn."""
    out: list[dict[str, Any]] = []
    pts = np.array([START, GOAL])
    while len(out) < n:
        c = rng.uniform(lo, hi, size=2)
        r = rng.uniform(r_lo, r_hi)
        if np.min(np.linalg.norm(pts - c, axis=1)) - r < keep_clear:
            continue
        out.append({"center": [float(c[0]), float(c[1])], "radius": float(r)})
    return out


def corridor_exists(
    doc: dict[str, Any],
    clearance: float = 1.0,
    bounds: tuple[float, float] = (0.0, 100.0),
    cell: float = 0.5,
) -> bool:
    """Whether a path with at least ``clearance`` to every static obstacle joins
    start and goal inside the square ``bounds`` (default: the paper's 100 m x
    100 m field; outside it a way round is always free).

    Conservative grid flood fill: a cell is free only if every point of it is
    more than ``clearance`` from every static obstacle, so ``True`` proves a
    corridor of width ``2 * clearance`` exists. It ignores the turn radius and
    speed limits, and dynamic obstacles.
    """
    lo, hi = bounds
    m = int(np.ceil((hi - lo) / cell))
    xs = lo + (np.arange(m) + 0.5) * cell
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    blocked = np.zeros((m, m), dtype=bool)
    pad = clearance + cell * np.sqrt(0.5)
    for o in doc.get("static_obstacles", []):
        (cx, cy), r = o["center"], o["radius"]
        blocked |= (gx - cx) ** 2 + (gy - cy) ** 2 < (r + pad) ** 2

    def index(p: Iterable[float]) -> tuple[int, int]:
        i, j = (int(np.floor((v - lo) / cell)) for v in p)
        return min(max(i, 0), m - 1), min(max(j, 0), m - 1)

    s, g = index(doc["start"]), index(doc["goal"])
    if blocked[s] or blocked[g]:
        return False
    seen = np.zeros_like(blocked)
    seen[s] = True
    queue = deque([s])
    while queue:
        i, j = queue.popleft()
        if (i, j) == g:
            return True
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < m and 0 <= b < m and not blocked[a, b] and not seen[a, b]:
                seen[a, b] = True
                queue.append((a, b))
    return False


def paper_random(seed: int, objective: str = "length") -> dict[str, Any]:
    """The paper's random static field (Sec. II.A).

    40 to 60 circles (count uniform), centres uniform in ``[5, 95]^2``, radii
    uniform in ``[4, 7]``, start (0, 0), goal (100, 100). A circle that would
    come within 1 m of the start or the goal is redrawn. Overlaps are allowed
    and no corridor is guaranteed (as in the paper).
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(40, 61))
    static = _random_circles(rng, n, 4.0, 7.0, keep_clear=1.0)
    return _doc(_name(f"paper_random-{seed}", objective), static, [], objective)


def dense(
    seed: int,
    objective: str = "length",
    corridor_clearance: float = 1.0,
    max_attempts: int = 100,
) -> dict[str, Any]:
    """A dense static field: 80 to 120 circles of radius 2 to 5.

    Centres uniform in ``[5, 95]^2``; circles are kept at least 2 m from the
    start and the goal. The field is redrawn (from the same generator, so still
    deterministic per seed) until :func:`corridor_exists` proves a corridor
    with ``corridor_clearance`` (default 1 m, width 2 m) inside the field
    ``[0, 100]^2``. About 1 draw in 10 is redrawn. Flyability under the turn
    radius and speed limits is not checked.
    """
    rng = np.random.default_rng(seed)
    for _ in range(max_attempts):
        n = int(rng.integers(80, 121))
        static = _random_circles(rng, n, 2.0, 5.0, keep_clear=2.0)
        doc = _doc(_name(f"dense-{seed}", objective), static, [], objective)
        if corridor_exists(doc, clearance=corridor_clearance):
            return doc
    raise RuntimeError(f"no feasible dense field for seed {seed}")


def figure9(variant: str = "paper", objective: str = "length") -> dict[str, Any]:
    """Figure 9: three moving circles of radius 7 at (75, 25), (95, 25), (75, 5).

    ``variant="paper"``: velocity (-6.25, -6.25) m/s as printed (they move
    parallel to the start-goal diagonal). ``variant="code"``: (-6.25, +6.25) m/s
    as in the authors' code (they cross the diagonal). Plus the irrelevant
    static circle :data:`IRRELEVANT_STATIC`.
    """
    vel = {"paper": [-6.25, -6.25], "code": [-6.25, 6.25]}
    if variant not in vel:
        raise ValueError("variant must be 'paper' or 'code'")
    dynamic = [
        {"center": c, "radius": 7.0, "velocity": list(vel[variant])}
        for c in ([75.0, 25.0], [95.0, 25.0], [75.0, 5.0])
    ]
    name = _name(f"figure9-{variant}", objective)
    return _doc(name, [dict(IRRELEVANT_STATIC)], dynamic, objective)


def figure10(variant: str = "paper", objective: str = "length") -> dict[str, Any]:
    """Figures 10 and 11 / Table 1: two moving circles of radius 10.

    (75, 25) with velocity (-4, 4) and (25, 75) with velocity (4, -4) m/s as
    printed (``variant="paper"``); +-5 m/s in the authors' code
    (``variant="code"``). Plus the irrelevant static circle
    :data:`IRRELEVANT_STATIC`. Use ``objective`` for the three rows of Table 1.
    """
    speed = {"paper": 4.0, "code": 5.0}
    if variant not in speed:
        raise ValueError("variant must be 'paper' or 'code'")
    s = speed[variant]
    dynamic = [
        {"center": [75.0, 25.0], "radius": 10.0, "velocity": [-s, s]},
        {"center": [25.0, 75.0], "radius": 10.0, "velocity": [s, -s]},
    ]
    name = _name(f"figure10-{variant}", objective)
    return _doc(name, [dict(IRRELEVANT_STATIC)], dynamic, objective)


def default_scenario() -> dict[str, Any]:
    """``paper_random(seed=1)``."""
    return paper_random(seed=1)


def write_scenarios(
    directory: str | Path,
    seeds: Iterable[int] = range(1, 11),
    objectives: Iterable[str] = ("length",),
) -> list[Path]:
    """Write the standard scenario set as JSON files; returns their paths.

    ``default.json``; ``paper_random-<seed>[-<objective>].json`` and
    ``dense-<seed>[-<objective>].json`` for each seed; ``figure9-<variant>``
    and ``figure10-<variant>[-<objective>]`` for both variants. The objective
    suffix is left off for ``"length"``.
    """
    seeds = list(seeds)
    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    docs: dict[str, dict[str, Any]] = {"default": default_scenario()}
    for obj in objectives:
        suffix = "" if obj == "length" else f"-{obj}"
        for seed in seeds:
            docs[f"paper_random-{seed}{suffix}"] = paper_random(seed, obj)
            docs[f"dense-{seed}{suffix}"] = dense(seed, obj)
        for variant in ("paper", "code"):
            docs[f"figure9-{variant}{suffix}"] = figure9(variant, obj)
            docs[f"figure10-{variant}{suffix}"] = figure10(variant, obj)
    paths = []
    for stem, doc in docs.items():
        path = out_dir / f"{stem}.json"
        path.write_text(json.dumps(doc, indent=2) + "\n")
        paths.append(path)
    return paths
