"""Benchmarks and the paper's results, side by side.

    python -m bench all [--quick] [--out docs]
    python -m bench render [--out docs]   # redo plots and markdown from <out>/benchmarks.json

Writes seeded scenario files to bench/out/scenarios/, runs every study, and
writes <out>/benchmarks.md, <out>/benchmarks.json and <out>/img/*.png.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# One BLAS thread: the SLSQP baseline's numpy calls otherwise spawn threads that fight the
# planner and each other for this machine's 2 cores, and its timings become meaningless.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument(
        "command", choices=["all", "render"], help="all: run every study; render: rewrite from JSON"
    )
    parser.add_argument("--quick", action="store_true", help="a few scenarios (CI size, < 1 min)")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="output directory (default: docs)")
    parser.add_argument("--scenarios", type=Path, default=None, help="where to write scenario JSON files")
    args = parser.parse_args(argv)

    from bench.report import render, run_all

    if args.command == "render":
        import json

        render(json.loads((args.out / "benchmarks.json").read_text()), args.out)
        print(f"wrote {args.out / 'benchmarks.md'}")
        return 0
    res = run_all(args.out, quick=args.quick, scenario_dir=args.scenarios)
    print(
        f"wrote {args.out / 'benchmarks.md'} and {args.out / 'benchmarks.json'} in {res['wall_time_s']:.0f} s"
    )
    for line in res["headline"]:
        print(f"- {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
