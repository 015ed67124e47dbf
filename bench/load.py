"""Bounded load test of ``POST /plan`` on loopback (httpx async clients).

Starts ``uavplan serve`` on 127.0.0.1 with ``--workers`` processes (or uses
``--url``), then for each concurrency level (default 1, 8, 32 clients) sends
paper-field windows (``paper_random`` seeds 1..10, start window) until
``--requests`` have been answered or ``--duration`` seconds have passed, and
reports throughput and p50/p95/p99 latency. As a baseline measured in the same
run, each level also sends ``GET /healthz`` the same way: the throughput of the
HTTP stack and of this load generator alone on this machine, which bounds what
``/plan`` could reach. Every request has a timeout, and the server it started
is always stopped.

    python -m bench.load --workers 2 --requests 600 --json load.json
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
from typing import Any

import httpx
from uavplan import scenarios


def window(
    seed: int, policy: str | None = None, state: str = "start", tail: int | None = None
) -> dict[str, Any]:
    """A ``POST /plan`` body on paper field ``seed``: the mission's first window (heading free), or
    with ``state="mid"`` the window after four committed segments (position, velocity and time from a
    planned mission), or with ``state="warm"`` that window with the previous window's look-ahead and
    tail as ``warm_start``, as a fleet in flight sends it."""
    doc = scenarios.paper_random(seed)
    st: dict[str, Any] = {"position": doc["start"], "time": 0.0}
    warm: list[Any] | None = None
    if state == "warm":
        import uavplan

        body = window(seed, policy, "mid", tail)
        previous = uavplan.plan_window(
            body["state"], body["goal"], body["static_obstacles"], objective="length", viability_tail=tail
        ).to_dict()
        flown = previous["segments"][0]
        p1, p2 = (flown["control_points"][1], flown["control_points"][2])
        dt = doc["limits"]["segment_time"]
        st = {
            "position": p2,
            "velocity": [2.0 * (p2[0] - p1[0]) / dt, 2.0 * (p2[1] - p1[1]) / dt],
            "time": flown["end_time"],
        }
        warm = [{"control_points": s["control_points"]} for s in previous["segments"][1:] + previous["tail"]]
    if state == "mid":
        import uavplan

        cp = uavplan.plan_mission(doc).control_points
        k = min(4, len(cp)) - 1
        p1, p2 = cp[k][1], cp[k][2]
        dt = doc["limits"]["segment_time"]
        st = {"position": p2.tolist(), "velocity": (2.0 * (p2 - p1) / dt).tolist(), "time": (k + 1) * dt}
    body = {
        "state": st,
        "goal": doc["goal"],
        "static_obstacles": doc["static_obstacles"],
        "objective": "length",
    }
    if warm is not None:
        body["warm_start"] = warm
    if policy is not None:
        body["start_policy"] = policy
    if tail is not None:
        body["viability_tail"] = tail
    return body


JSON = {"content-type": "application/json"}


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    k = (len(s) - 1) * q
    lo = int(k)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


async def run_level(
    url: str,
    clients: int,
    total: int,
    duration: float,
    bodies: list[bytes] | None,
    headers: dict[str, str],
) -> dict[str, Any]:
    """``POST /plan`` with ``bodies`` in turn, or ``GET /healthz`` when ``bodies`` is None."""
    latencies: list[float] = []
    statuses: dict[str, int] = {}
    sent = 0
    stop_at = time.perf_counter() + duration
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=10.0, limits=limits, headers=headers) as http:

        async def worker(i: int) -> None:
            nonlocal sent
            while sent < total and time.perf_counter() < stop_at:
                body = bodies[sent % len(bodies)] if bodies else None
                sent += 1
                t0 = time.perf_counter()
                try:
                    if body is None:
                        r = await http.get("/healthz")
                    else:
                        r = await http.post("/plan", content=body, headers=JSON)
                    key = str(r.status_code)
                except httpx.HTTPError as e:
                    key = type(e).__name__
                latencies.append(time.perf_counter() - t0)
                statuses[key] = statuses.get(key, 0) + 1

        began = time.perf_counter()
        await asyncio.gather(*(worker(i) for i in range(clients)))
        wall = time.perf_counter() - began
    ms = [x * 1e3 for x in latencies]
    return {
        "clients": clients,
        "requests": len(ms),
        "statuses": statuses,
        "wall_s": wall,
        "throughput_rps": len(ms) / wall if wall > 0 else float("nan"),
        "p50_ms": percentile(ms, 0.50),
        "p95_ms": percentile(ms, 0.95),
        "p99_ms": percentile(ms, 0.99),
    }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(workers: int) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    cmd = [sys.executable, "-m", "uavplan.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    cmd += ["--workers", str(workers)]
    env = {**os.environ}
    env.pop("UAVPLAN_API_KEY", None)
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 30
    while time.time() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            if httpx.get(f"{url}/readyz", timeout=2.0).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    stop_server(proc)
    raise RuntimeError("server did not become ready within 30 s")


def stop_server(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default=None, help="an already running service (default: start one)")
    p.add_argument("--workers", type=int, default=2, help="uvicorn workers of the started server")
    p.add_argument("--clients", default="1,8,32", help="comma-separated concurrency levels")
    p.add_argument("--requests", type=int, default=400, help="requests per level (upper bound)")
    p.add_argument("--duration", type=float, default=20.0, help="seconds per level (upper bound)")
    p.add_argument("--warmup", type=int, default=20, help="unmeasured requests first")
    p.add_argument("--api-key", default=os.environ.get("UAVPLAN_API_KEY"))
    p.add_argument("--json", default=None, help="also write the results here")
    p.add_argument("--markdown", default=None, help="also write a markdown report here (e.g. docs/load.md)")
    p.add_argument("--policy", default=None, help="start_policy of the requests (default: the server's)")
    p.add_argument(
        "--state",
        choices=["start", "mid", "warm"],
        default="start",
        help="first windows, mid-mission windows, or those with the previous plan as warm_start",
    )
    p.add_argument("--tail", type=int, default=None, help="viability_tail of the requests")
    args = p.parse_args(argv)

    bodies = [json.dumps(window(seed, args.policy, args.state, args.tail)).encode() for seed in range(1, 11)]
    headers = {"X-API-Key": args.api_key} if args.api_key and args.url else {}
    proc = None
    url = args.url
    if url is None:
        proc, url = start_server(args.workers)
    try:
        asyncio.run(run_level(url, 1, args.warmup, 30.0, bodies, headers))
        results = []
        for c in args.clients.split(","):
            r = asyncio.run(run_level(url, int(c), args.requests, args.duration, bodies, headers))
            base = asyncio.run(run_level(url, int(c), args.requests, args.duration, None, headers))
            r["healthz_rps"] = base["throughput_rps"]
            r["healthz_p99_ms"] = base["p99_ms"]
            results.append(r)
    finally:
        if proc is not None:
            stop_server(proc)
    print(
        f"POST /plan on paper fields, {url}, workers={args.workers if proc else '?'}, {os.cpu_count()} CPUs"
    )
    print(
        f"{'clients':>7} {'requests':>8} {'req/s':>8} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8} "
        f"{'healthz req/s':>13} {'ratio':>6}  statuses"
    )
    for r in results:
        print(
            f"{r['clients']:>7} {r['requests']:>8} {r['throughput_rps']:>8.1f} {r['p50_ms']:>8.1f} "
            f"{r['p95_ms']:>8.1f} {r['p99_ms']:>8.1f} {r['healthz_rps']:>13.1f} "
            f"{r['throughput_rps'] / r['healthz_rps']:>6.2f}  {r['statuses']}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"url": url, "workers": args.workers, "results": results}, f, indent=2)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown(args, results))
    return 0


def markdown(args: argparse.Namespace, results: list[dict[str, Any]]) -> str:
    import platform

    import uavplan

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    d = uavplan.defaults()
    lines = [
        "# Load test of `POST /plan`",
        "",
        "Generated by `python -m bench.load "
        + " ".join(a for a in sys.argv[1:] if not a.startswith("--markdown") and a != args.markdown)
        + "` — do not edit by hand.",
        "",
        f"Machine: {os.cpu_count()} CPUs ({platform.platform()}), shared; the load generator runs on "
        f"the same cores as the {args.workers} uvicorn workers. git {commit.strip() or 'n/a'}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. Requests: paper random fields 1–10, "
        f"{args.state} window, length objective, server defaults otherwise (start policy "
        f"`{args.policy or d['start_policy']}`, guidance `{d['guidance']}`, viability tail "
        f"{d['viability_tail'] if args.tail is None else args.tail}). *healthz req/s* is `GET /healthz` sent "
        "the same way right after: what the "
        "HTTP stack and the generator alone reach here, the ceiling for `/plan`.",
        "",
        "| clients | requests | req/s | p50 ms | p95 ms | p99 ms | healthz req/s | req/s / healthz "
        "| statuses |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in results:
        lines.append(
            f"| {r['clients']} | {r['requests']} | {r['throughput_rps']:.1f} | {r['p50_ms']:.1f} | "
            f"{r['p95_ms']:.1f} | {r['p99_ms']:.1f} | {r['healthz_rps']:.1f} | "
            f"{r['throughput_rps'] / r['healthz_rps']:.2f} | {r['statuses']} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
