"""What the Python path of ``uavplan.plan_window`` costs on top of the core.

    python -m bench.python_path [--obstacles 50] [--calls 400] [--repeats 5]

Plans the same start window of a fixed field (the first ``--obstacles``
circles of paper fields 1, 2, ... taken in turn) again
and again through ``uavplan.plan_window`` with the obstacles as a list of
dicts and as an (n, 3) numpy array, and prints, per input form, the median
and p90 of the wall time per call and of the core's own ``solve_time_ms``,
and their difference: the cost of the boundary (argument conversion,
result construction, the GIL hand-off). It runs against whatever
``uavplan`` is installed, so the same command measures two builds side by
side on a loaded machine (alternate them and compare the differences).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np
import uavplan
from uavplan import scenarios


def _field(n: int) -> list[dict[str, Any]]:
    """``n`` circles from the core's paper fields; every one keeps clear of the start."""
    circles: list[dict[str, Any]] = []
    seed = 1
    while len(circles) < n:
        circles += scenarios.paper_random(seed)["static_obstacles"]
        seed += 1
    return circles[:n]


def _measure(obstacles: Any, calls: int) -> tuple[list[float], list[float]]:
    wall, core = [], []
    for _ in range(calls):
        began = time.perf_counter()
        r = uavplan.plan_window({"position": [0.0, 0.0], "velocity": [9.0, 9.0]}, [100.0, 100.0], obstacles)
        wall.append((time.perf_counter() - began) * 1e3)
        core.append(float(r.stats["solve_time_ms"]))
    return wall, core


def _p(v: list[float], q: float) -> float:
    return sorted(v)[min(len(v) - 1, int(q * len(v)))]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--obstacles", type=int, default=50)
    parser.add_argument("--calls", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    dicts = _field(args.obstacles)
    array = np.array([[*o["center"], o["radius"]] for o in dicts])
    for name, obstacles in (("dicts", dicts), ("numpy", array)):
        wall: list[float] = []
        core: list[float] = []
        for _ in range(args.repeats):
            w, c = _measure(obstacles, args.calls)
            wall += w
            core += c
        over = [a - b for a, b in zip(wall, core, strict=True)]
        print(
            f"{name:<6} wall median {statistics.median(wall):.3f} ms p90 {_p(wall, 0.9):.3f} | "
            f"core median {statistics.median(core):.3f} ms | "
            f"boundary median {statistics.median(over):.3f} ms p90 {_p(over, 0.9):.3f}"
        )


if __name__ == "__main__":
    main()
