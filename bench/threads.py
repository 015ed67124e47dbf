"""Plan throughput with one thread against two: the Rust core releases the
GIL, so two threads on two cores should plan nearly twice as fast.

    python -m bench.threads [--missions N] [--repeats R]

Prints the median missions/s of each and their ratio, measured in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

import uavplan
from uavplan import scenarios


def _throughput(docs: list[dict], threads: int) -> float:
    began = time.perf_counter()
    with ThreadPoolExecutor(max_workers=threads) as pool:
        list(pool.map(uavplan.plan_mission, docs))
    return len(docs) / (time.perf_counter() - began)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--missions", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    docs = [scenarios.paper_random(seed) for seed in range(1, args.missions + 1)]
    one, two = [], []
    for _ in range(args.repeats):
        one.append(_throughput(docs, 1))
        two.append(_throughput(docs, 2))
    m1, m2 = statistics.median(one), statistics.median(two)
    print(f"1 thread : {m1:.2f} missions/s (median of {args.repeats})")
    print(f"2 threads: {m2:.2f} missions/s (median of {args.repeats})")
    print(f"speed-up : {m2 / m1:.2f}x")


if __name__ == "__main__":
    main()
