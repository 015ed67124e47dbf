"""Memory of one service worker through distinct large maps (issue 20, finding 1).

Starts ``uavplan serve`` with one worker (uvicorn then serves in its own process), sends
``--maps`` ``POST /plan`` windows, each with a distinct field of ``--obstacles`` static circles
(so each builds and offers the guide cache a new guide), and reads the process's resident set
(``VmRSS``) and the cache's own gauges from ``/metrics`` after each. Prints a Markdown table.

    python -m bench.memory --maps 16 --obstacles 1200
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import httpx

from bench.load import start_server, stop_server


def field(k: int, n: int) -> list[dict[str, Any]]:
    """``n`` circles of radius 2 m off the flight path, shifted by ``k`` so every map differs."""
    return [
        {
            "center": [300 + 10 * k + 900 * ((i * 0.618034) % 1), 300 + 900 * ((i * 0.754878) % 1)],
            "radius": 2.0,
        }
        for i in range(n)
    ]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def gauges(text: str) -> dict[str, float]:
    return {
        line.split(" ")[0]: float(line.split(" ")[1])
        for line in text.splitlines()
        if line.startswith("uavplan_guide_cache")
    }


def measure(maps: int, obstacles: int, budget_ms: float) -> dict[str, Any]:
    """One worker's resident set and guide-cache gauges after each of ``maps`` windows, each on a
    distinct field of ``obstacles`` circles."""
    proc, url = start_server(1)
    rows: list[dict[str, Any]] = []
    try:
        with httpx.Client(base_url=url, timeout=120) as http:
            before = rss_mb(proc.pid)
            for k in range(maps):
                body = {
                    "state": {"position": [0, 0], "velocity": [9, 9]},
                    "goal": [100, 100],
                    "static_obstacles": field(k, obstacles),
                    "time_budget_ms": budget_ms,
                }
                status = http.post("/plan", json=body).status_code
                g = gauges(http.get("/metrics").text)
                rows.append(
                    {
                        "status": status,
                        "rss_mb": rss_mb(proc.pid),
                        "cache_mb": g["uavplan_guide_cache_bytes"] / 2**20,
                        "guides": g["uavplan_guide_cache_guides"],
                    }
                )
            bound = g["uavplan_guide_cache_max_bytes"] / 2**20
    finally:
        stop_server(proc)
    return {
        "maps": maps,
        "obstacles": obstacles,
        "before_mb": before,
        "peak_mb": max(r["rss_mb"] for r in rows),
        "cache_bound_mb": bound,
        "statuses": sorted({r["status"] for r in rows}),
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--maps", type=int, default=16)
    p.add_argument("--obstacles", type=int, default=1200)
    p.add_argument("--budget-ms", type=float, default=10_000)
    args = p.parse_args(argv)
    m = measure(args.maps, args.obstacles, args.budget_ms)
    rows = ["| map | status | RSS MB | cache MB | guides kept |", "| --- | --- | --- | --- | --- |"]
    rows.append(f"| before | | {m['before_mb']:.0f} | 0 | 0 |")
    rows += [
        f"| {k + 1} | {r['status']} | {r['rss_mb']:.0f} | {r['cache_mb']:.0f} | {r['guides']:.0f} |"
        for k, r in enumerate(m["rows"])
    ]
    print(
        f"{args.maps} maps of {args.obstacles} circles, one worker, "
        f"guide cache bound {m['cache_bound_mb']:.0f} MiB\n"
    )
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
