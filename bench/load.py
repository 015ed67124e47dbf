"""Bounded load test of ``POST /plan`` and ``POST /plan/batch`` on loopback (httpx async clients).

Starts ``uavplan serve`` on 127.0.0.1 with ``--workers`` processes (or uses
``--url``), then for each window state (``--states``: first windows, mid-mission
windows, warm windows continuing the previous answer) and each concurrency
level (default 1, 8, 32 clients) sends paper-field windows (``paper_random``
seeds 1..10) until ``--requests`` have been answered or ``--duration`` seconds
have passed, and reports throughput and p50/p95/p99 latency. With ``--batch N``
it also sends ``POST /plan/batch`` with N mid-mission windows each and reports
windows per second. As a baseline measured in the same run, each level also
sends ``GET /healthz`` the same way: the throughput of the HTTP stack and of
this load generator alone on this machine, which bounds what ``/plan`` could
reach. Every request has a timeout, and the server it started is always stopped.

    python -m bench.load --workers 2 --states start,warm,mid --batch 100 --markdown docs/load.md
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
    planned mission), or with ``state="warm"`` the fifth window of a client flying the mission window
    by window (:func:`mission_windows`): with the previous answer as ``warm_start`` and
    ``warm_start_backup``, as a fleet in flight sends it."""
    doc = scenarios.paper_random(seed)
    st: dict[str, Any] = {"position": doc["start"], "time": 0.0}
    if state == "warm":
        return {**mission_windows(seed, 4, policy, tail)[-1], "objective": "length"}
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
    if policy is not None:
        body["start_policy"] = policy
    if tail is not None:
        body["viability_tail"] = tail
    return body


def continued(body: dict[str, Any], answer: dict[str, Any]) -> dict[str, Any] | None:
    """The next ``POST /plan`` body of a client flying ``answer``'s first segment, as the guide
    says: state at the segment's end, ``warm_start`` the plan up to its backup,
    ``warm_start_backup`` the backup (a ``continue`` answer may hold one segment before it), and
    ``resume_rescue_after`` where a ``continue`` answer's rescue stopped. None when the answer
    arrives or leaves nothing after its first segment."""
    segments = answer["segments"]
    flying = answer["status"] in ("ok", "deadline", "continue")
    if answer["reached_goal"] or not flying or len(segments) + len(answer["backup"]) < 2:
        return None
    flown = segments[0]
    (_, p1, p2), dt = flown["control_points"], flown["end_time"] - flown["start_time"]
    state = {
        "position": p2,
        "velocity": [2.0 * (p2[0] - p1[0]) / dt, 2.0 * (p2[1] - p1[1]) / dt],
        "time": flown["end_time"],
    }
    return {
        **body,
        "state": state,
        "warm_start": segments[1 : answer["backup_follows"]],
        "warm_start_backup": answer["backup"],
        "resume_rescue_after": answer.get("resume_rescue_after", 0),
    }


def mission_windows(
    seed: int, count: int, policy: str | None = None, tail: int | None = None
) -> list[dict[str, Any]]:
    """Up to ``count`` ``POST /plan`` bodies along paper field ``seed``'s mission, from its second
    window on, each continuing the previous one's answer (:func:`continued`), as a fleet in flight
    sends them."""
    import uavplan

    doc = scenarios.paper_random(seed)
    body: dict[str, Any] | None = {
        "state": {"position": doc["start"], "time": 0.0},
        "goal": doc["goal"],
        "static_obstacles": doc["static_obstacles"],
        **({} if policy is None else {"start_policy": policy}),
        **({} if tail is None else {"viability_tail": tail}),
    }
    out: list[dict[str, Any]] = []
    while body is not None and len(out) < count:
        try:
            answer = uavplan.plan_window(**body).to_dict()
        except uavplan.InfeasibleError:
            break  # nothing to fly on: the mission ends here
        body = continued(body, answer)
        if body is not None:
            out.append(body)
    return out


def mid_mission_windows(seeds: Any, per_mission: int) -> list[dict[str, Any]]:
    """``per_mission`` mid-mission bodies (:func:`mission_windows`) of each paper field in
    ``seeds``, mission after mission."""
    return [w for seed in seeds for w in mission_windows(seed, per_mission)]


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
    path: str = "/plan",
) -> dict[str, Any]:
    """``POST path`` with ``bodies`` in turn, or ``GET /healthz`` when ``bodies`` is None. For
    ``/plan/batch``, ``windows`` counts the statuses of the windows in the answers."""
    latencies: list[float] = []
    statuses: dict[str, int] = {}
    windows: dict[str, int] = {}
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
                        r = await http.post(path, content=body, headers=JSON)
                    key = str(r.status_code)
                    if path == "/plan/batch" and r.status_code == 200:
                        for entry in r.json()["results"]:
                            windows[entry["status"]] = windows.get(entry["status"], 0) + 1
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
        "windows": windows,
        # Windows answered with a plan or a continuation, not error entries.
        "windows_per_s": sum(n for s, n in windows.items() if s != "error") / wall
        if wall > 0
        else float("nan"),
    }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(workers: int, settings: dict[str, str] | None = None) -> tuple[subprocess.Popen, str]:
    """``uavplan serve`` on a free loopback port with ``workers`` processes, the server's settings
    from the environment (without an API key) and ``settings`` (``UAVPLAN_*`` variables)."""
    port = _free_port()
    cmd = [sys.executable, "-m", "uavplan.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    cmd += ["--workers", str(workers)]
    env = {**os.environ}
    env.pop("UAVPLAN_API_KEY", None)
    env.update(settings or {})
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
        "--states",
        default="start",
        help="comma-separated: start (first windows), mid (mid-mission, no warm start), "
        "warm (mid-mission with the previous answer as warm_start and warm_start_backup)",
    )
    p.add_argument("--tail", type=int, default=None, help="viability_tail of the requests")
    p.add_argument(
        "--batch",
        type=int,
        default=0,
        help="also POST /plan/batch with this many mid-mission windows a batch",
    )
    p.add_argument("--batch-clients", default="1,2,4", help="concurrency levels of the batches")
    p.add_argument("--batch-fields", type=int, default=20, help="paper fields the batches' windows come from")
    p.add_argument(
        "--first-field",
        type=int,
        default=1,
        help="the first paper field of the requests (e.g. 60001, held out from tuning)",
    )
    args = p.parse_args(argv)

    headers = {"X-API-Key": args.api_key} if args.api_key and args.url else {}
    proc = None
    url = args.url
    if url is None:
        proc, url = start_server(args.workers)
    sections: list[tuple[str, list[dict[str, Any]]]] = []
    try:
        for state in args.states.split(","):
            bodies = [
                json.dumps(window(seed, args.policy, state, args.tail)).encode()
                for seed in range(args.first_field, args.first_field + 10)
            ]
            sections.append((state, measure(url, args, args.clients, bodies, headers, "/plan")))
        if args.batch:
            sections.append(
                ("batch", measure(url, args, args.batch_clients, batches(args), headers, "/plan/batch"))
            )
    finally:
        if proc is not None:
            stop_server(proc)
    print(f"{url}, workers={args.workers if proc else '?'}, {os.cpu_count()} CPUs")
    for state, results in sections:
        print(f"-- {state}")
        for r in results:
            print(
                f"clients {r['clients']:>3} requests {r['requests']:>5} req/s {r['throughput_rps']:>7.1f} "
                f"windows/s {r['windows_per_s']:>7.1f} p50 {r['p50_ms']:>7.1f} p99 {r['p99_ms']:>7.1f} ms "
                f"healthz req/s {r['healthz_rps']:>7.1f}  {r['statuses']} {r['windows'] or ''}"
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"url": url, "workers": args.workers, "sections": dict(sections)}, f, indent=2)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown(args, sections))
    return 0


def batches(args: argparse.Namespace) -> list[bytes]:
    """``POST /plan/batch`` bodies of ``args.batch`` mid-mission windows each, drawn in turn from
    ``args.batch_fields`` paper fields' missions from ``args.first_field``."""
    first = args.first_field
    windows = mid_mission_windows(range(first, first + args.batch_fields), per_mission=8)
    k = args.batch
    rounds = [windows[i : i + k] for i in range(0, len(windows) - k + 1, k)] or [windows[:k]]
    return [json.dumps({"windows": batch}).encode() for batch in rounds]


def measure(
    url: str, args: argparse.Namespace, levels: str, bodies: list[bytes], headers: dict[str, str], path: str
) -> list[dict[str, Any]]:
    """Each concurrency level of ``levels`` against ``path``, then ``GET /healthz`` the same way."""
    asyncio.run(run_level(url, 1, args.warmup, 30.0, bodies, headers, path))
    results = []
    for c in levels.split(","):
        r = asyncio.run(run_level(url, int(c), args.requests, args.duration, bodies, headers, path))
        base = asyncio.run(run_level(url, int(c), args.requests, args.duration, None, headers))
        r["healthz_rps"] = base["throughput_rps"]
        r["healthz_p99_ms"] = base["p99_ms"]
        results.append(r)
    return results


STATE_NAMES = {
    "start": "first windows of paper fields {fields} (heading free, no warm start)",
    "mid": "the window after four committed segments of paper fields {fields}, without a warm start",
    "warm": "the fifth window of paper fields {fields}, with the previous answer as `warm_start` and "
    "`warm_start_backup`, as a client in flight sends it",
}


def fields(first: int, count: int) -> str:
    return f"{first}–{first + count - 1}"


def markdown(args: argparse.Namespace, sections: list[tuple[str, list[dict[str, Any]]]]) -> str:
    import platform

    import uavplan

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    d = uavplan.defaults()
    command = " ".join(a for a in sys.argv[1:] if not a.startswith("--markdown") and a != args.markdown)
    lines = [
        "# Load test of `POST /plan`",
        "",
        f"Generated by `python -m bench.load {command}` — do not edit by hand.",
        "",
        f"Machine: {os.cpu_count()} CPUs ({platform.platform()}), shared; the load generator runs on "
        f"the same cores as the {args.workers} uvicorn workers. git {commit.strip() or 'n/a'}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. Length objective, server defaults "
        f"otherwise (start policy `{args.policy or d['start_policy']}`, guidance `{d['guidance']}`, "
        f"viability tail {d['viability_tail'] if args.tail is None else args.tail}, "
        f"solve budget {d['solve_budget']}). "
        "*healthz req/s* is `GET /healthz` sent the same way right after each level: what the HTTP stack "
        "and the generator alone reach here, the ceiling for `/plan`. A 429 is the admission control "
        "refusing work beyond the solver slots and queue at once.",
    ]
    for state, results in sections:
        lines += ["", *section(state, results, args)]
    return "\n".join(lines) + "\n"


def section(state: str, results: list[dict[str, Any]], args: argparse.Namespace) -> list[str]:
    """The table of one state's levels (or of the batches')."""
    if state == "batch":
        head = [
            f"## `POST /plan/batch`, {args.batch} mid-mission windows a batch",
            "",
            f"Windows 2–9 of the missions of paper fields {fields(args.first_field, args.batch_fields)}, "
            "each continuing the "
            "previous answer as a client in flight does (`bench.load.mission_windows`), in batches "
            "of consecutive windows. *windows/s* counts the windows answered with a plan (`ok`, "
            "`deadline`, `continue` or `infeasible`), not error entries; *window statuses* counts all by "
            "their `status`. An `error` entry here is a window whose budget (`time_budget_ms`, default "
            "from the server's settings, counted from the batch's arrival) ran out behind the other "
            "windows: a 503 entry.",
            "",
            "| clients | batches | windows/s | batch p50 ms | batch p99 ms | healthz req/s "
            "| windows/s / healthz | statuses | window statuses |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        return head + [
            f"| {r['clients']} | {r['requests']} | {r['windows_per_s']:.1f} | {r['p50_ms']:.1f} | "
            f"{r['p99_ms']:.1f} | {r['healthz_rps']:.1f} | {r['windows_per_s'] / r['healthz_rps']:.2f} | "
            f"{r['statuses']} | {r['windows']} |"
            for r in results
        ]
    head = [
        f"## `POST /plan`, {state} windows",
        "",
        f"Requests: {STATE_NAMES[state].format(fields=fields(args.first_field, 10))}.",
        "",
        "| clients | requests | req/s | p50 ms | p95 ms | p99 ms | healthz req/s | req/s / healthz "
        "| statuses |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    return head + [
        f"| {r['clients']} | {r['requests']} | {r['throughput_rps']:.1f} | {r['p50_ms']:.1f} | "
        f"{r['p95_ms']:.1f} | {r['p99_ms']:.1f} | {r['healthz_rps']:.1f} | "
        f"{r['throughput_rps'] / r['healthz_rps']:.2f} | {r['statuses']} |"
        for r in results
    ]


if __name__ == "__main__":
    sys.exit(main())
