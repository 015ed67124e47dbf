"""The scenario generators: the Rust core's, the only ones.

Every function returns the core's scenario document (``Scenario::generated`` in
``crates/planner/src/scenario.rs``) as plain, JSON-serialisable Python values:
``name``, ``start``, ``goal``, ``start_velocity``, ``static_obstacles``
(``center``, ``radius``), ``dynamic_obstacles`` (``center`` at mission time 0,
``radius``, ``velocity``), ``limits``, ``segments_per_window``, ``objective``
and the planner's other settings, each at the core's default where the
generator sets nothing else (``None`` where that default is "none given").

A seed gives the same field here, in Rust (``Scenario::paper_random``), at the
service's ``GET /scenarios/{kind}`` and in the viewer, on every machine: the
draws come from the core's seeded ChaCha8 generator. Names are
``paper_random-<seed>``, ``dense-<seed>``, ``figure9-<variant>`` and
``figure10-<variant>``, with ``-<objective>`` added for any objective but
length. A bad argument raises :class:`uavplan.InvalidInputError` (a
``ValueError``) naming it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from uavplan import _core

__all__ = [
    "DEFAULT_LIMITS",
    "GOAL",
    "START",
    "default_scenario",
    "dense",
    "figure9",
    "figure10",
    "generate",
    "paper_random",
    "write_scenarios",
]


def _point(xy: list[float]) -> tuple[float, float]:
    x, y = xy
    return float(x), float(y)


_DEFAULT_SCENARIO: dict[str, Any] = _core.defaults()["scenario"]
#: The core's default limits (segment duration, length bounds, turn radius).
DEFAULT_LIMITS: dict[str, Any] = _DEFAULT_SCENARIO["limits"]
#: Where every generated mission starts and ends, m: the core's defaults.
START = _point(_DEFAULT_SCENARIO["start"])
GOAL = _point(_DEFAULT_SCENARIO["goal"])


def generate(kind: str, seed: int = 1, objective: str = "length", variant: str = "paper") -> dict[str, Any]:
    """The core's scenario of ``kind`` (``"paper"``, ``"dense"``, ``"figure9"`` or
    ``"figure10"``): ``seed`` draws the two random fields, ``variant`` (``"paper"``
    or ``"code"``) picks the figures' velocities."""
    return _core.scenario(kind, seed, objective, variant)


def paper_random(seed: int, objective: str = "length") -> dict[str, Any]:
    """The paper's random static field (Sec. II.A).

    40 to 60 circles (count uniform), centres uniform in ``[5, 95]^2``, radii
    uniform in ``[4, 7]``, start (0, 0), goal (100, 100). A circle that would
    come within 1 m of the start or the goal is redrawn. Overlaps are allowed
    and no corridor is guaranteed (as in the paper).
    """
    return generate("paper", seed, objective)


def dense(seed: int, objective: str = "length") -> dict[str, Any]:
    """A dense static field: 80 to 120 circles of radius 2 to 5.

    Centres uniform in ``[5, 95]^2``; circles are kept more than 2 m from the
    start and the goal. The field is redrawn (from the same generator, so still
    deterministic per seed) until a corridor of 1 m clearance joins start and
    goal (the shortest path around the circles grown by 1 m exists).
    Flyability under the turn radius and speed limits is not checked.
    """
    return generate("dense", seed, objective)


def figure9(variant: str = "paper", objective: str = "length") -> dict[str, Any]:
    """Figure 9: three moving circles of radius 7 at (75, 25), (95, 25), (75, 5).

    ``variant="paper"``: velocity (-6.25, -6.25) m/s as printed (they move
    parallel to the start-goal diagonal). ``variant="code"``: (-6.25, +6.25) m/s
    as in the authors' code (they cross the diagonal). Plus the static circle
    the paper mentions without giving it, put far off the path at (10, 90), r = 4.
    """
    return generate("figure9", objective=objective, variant=variant)


def figure10(variant: str = "paper", objective: str = "length") -> dict[str, Any]:
    """Figures 10 and 11 / Table 1: two moving circles of radius 10.

    (75, 25) with velocity (-4, 4) and (25, 75) with velocity (4, -4) m/s as
    printed (``variant="paper"``); +-5 m/s in the authors' code
    (``variant="code"``). Plus the static circle of :func:`figure9`. Use
    ``objective`` for the three rows of Table 1.
    """
    return generate("figure10", objective=objective, variant=variant)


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
    and ``figure10-<variant>[-<objective>]`` for both variants. Each file is
    named after its document, so the objective suffix is left off for
    ``"length"``.
    """
    seeds = list(seeds)
    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    docs: dict[str, dict[str, Any]] = {"default": default_scenario()}
    for obj in objectives:
        for seed in seeds:
            for doc in (paper_random(seed, obj), dense(seed, obj)):
                docs[doc["name"]] = doc
        for variant in ("paper", "code"):
            for doc in (figure9(variant, obj), figure10(variant, obj)):
                docs[doc["name"]] = doc
    paths = []
    for stem, doc in docs.items():
        path = out_dir / f"{stem}.json"
        path.write_text(json.dumps(doc, indent=2) + "\n")
        paths.append(path)
    return paths
