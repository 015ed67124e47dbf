"""The service under overload and hostile clients, against issue 20's bar, on a real server.

Each section starts ``uavplan serve`` (default settings unless it says otherwise), attacks it as
the issue's findings did, and reports what it measured next to the bar:

- ``memory``: one worker through 16 distinct 1,200-obstacle maps (:mod:`bench.memory`), its
  peak resident set (bar: under 500 MB);
- ``burst``: 20 missions with a 30 s budget sent at once to 2 workers, while ``GET /healthz`` is
  polled on fresh connections (bar: its p99 at most 100 ms, every refusal a 429 within 1 s, no
  admitted mission answered later than 1.1x its budget);
- ``metrics``: 3,000 requests with invented methods, then the size of ``/metrics`` (bar: under
  100 KB);
- ``stalls``: a body promised and never sent, headers begun and never ended, and 200 connections
  that send nothing: how long the server holds each, and whether ``/healthz`` is still served
  meanwhile (bar: a stalled body dropped within 15 s);
- ``fuzz``: schemathesis against the live OpenAPI schema (bar: 0 5xx in 5,000 cases).

Writes Markdown (``--markdown docs/overload.md``); figures live only in that generated file.

    python -m bench.overload --markdown docs/overload.md
"""

from __future__ import annotations

import argparse
import json
import platform
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import httpx

from bench import memory
from bench.load import percentile, start_server, stop_server

MB = 1e6


# --- burst ------------------------------------------------------------------------------


def corridor_mission(budget_ms: float, seed: int = 5) -> dict[str, Any]:
    """A 20 km mission through a corridor of 4,000 circles: each window sees several, so the
    mission runs until its time budget ends, as the issue's 30 s missions did."""
    rng = random.Random(seed)
    obstacles = [
        {"center": [rng.uniform(50, 20_000), rng.uniform(-60, 60)], "radius": rng.uniform(2, 6)}
        for _ in range(4000)
    ]
    return {"start": [0, 0], "goal": [20_500, 0], "static_obstacles": obstacles, "time_budget_ms": budget_ms}


class HealthPoller:
    """``GET /healthz`` every ``period_s`` on a fresh connection each (as an orchestrator probes),
    in a thread, until stopped; keeps each probe's latency."""

    def __init__(self, url: str, period_s: float = 0.05) -> None:
        self.url, self.period_s = url, period_s
        self.latencies_ms: list[float] = []
        self.failures: Counter[str] = Counter()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def __enter__(self) -> HealthPoller:
        self._thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self._stop.set()
        self._thread.join()

    def _poll(self) -> None:
        # One client (building one costs tens of milliseconds), but no connection kept alive.
        with httpx.Client(timeout=10, limits=httpx.Limits(max_keepalive_connections=0)) as http:
            while not self._stop.is_set():
                self._probe(http)
                self._stop.wait(self.period_s)

    def _probe(self, http: httpx.Client) -> None:
        t0 = time.perf_counter()
        try:
            status = http.get(f"{self.url}/healthz").status_code
            if status != 200:
                self.failures[str(status)] += 1
        except httpx.HTTPError as e:
            self.failures[type(e).__name__] += 1
        self.latencies_ms.append((time.perf_counter() - t0) * 1e3)


def burst(missions: int, budget_ms: float, workers: int) -> dict[str, Any]:
    """``missions`` identical ``POST /missions`` released at once, each on its own connection."""
    body = json.dumps(corridor_mission(budget_ms)).encode()
    proc, url = start_server(workers)
    answers: list[tuple[int, float]] = []
    lock = threading.Lock()
    go = threading.Barrier(missions)

    def send() -> None:
        with httpx.Client(base_url=url, timeout=budget_ms / 1e3 * 3 + 30) as http:
            go.wait()
            t0 = time.perf_counter()
            status = http.post("/missions", content=body, headers={"content-type": "application/json"})
            with lock:
                answers.append((status.status_code, time.perf_counter() - t0))

    try:
        with HealthPoller(url) as idle:  # the baseline, in the same run: the server idle
            time.sleep(3.0)
        with HealthPoller(url) as health:
            threads = [threading.Thread(target=send) for _ in range(missions)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
    finally:
        stop_server(proc)
    refused = [s for code, s in answers if code == 429]
    admitted = [s for code, s in answers if code != 429]
    return {
        "missions": missions,
        "workers": workers,
        "budget_ms": budget_ms,
        "statuses": dict(Counter(str(code) for code, _ in answers)),
        "refused_max_s": max(refused, default=float("nan")),
        "admitted_max_ratio": max(admitted, default=float("nan")) / (budget_ms / 1e3),
        "healthz_p50_ms": percentile(health.latencies_ms, 0.5),
        "healthz_p99_ms": percentile(health.latencies_ms, 0.99),
        "healthz_max_ms": max(health.latencies_ms, default=float("nan")),
        "healthz_probes": len(health.latencies_ms),
        "idle_healthz_p50_ms": percentile(idle.latencies_ms, 0.5),
        "idle_healthz_p99_ms": percentile(idle.latencies_ms, 0.99),
        "healthz_failures": dict(health.failures),
    }


# --- metrics ----------------------------------------------------------------------------


def metrics_growth(requests: int) -> dict[str, Any]:
    proc, url = start_server(1)
    try:
        with httpx.Client(base_url=url, timeout=10) as http:
            before = len(http.get("/metrics").content)
            for i in range(requests):
                http.request(f"INVENTED{i}", f"/invented/{i}")
            after = len(http.get("/metrics").content)
    finally:
        stop_server(proc)
    return {"requests": requests, "before_bytes": before, "after_bytes": after}


# --- slow clients -----------------------------------------------------------------------


def held_for(host: str, port: int, sent: bytes, limit_s: float) -> float:
    """Seconds until the server closes a connection that sent ``sent`` and then nothing
    (``inf`` when still open after ``limit_s``)."""
    with socket.create_connection((host, port)) as s:
        s.sendall(sent)
        t0 = time.perf_counter()
        s.settimeout(limit_s)
        try:
            while s.recv(4096):
                pass  # a 408 or 503 answer, then the close
        except TimeoutError:
            return float("inf")
        except ConnectionResetError:
            pass
        return time.perf_counter() - t0


def half_open(url: str, connections: int, after_s: float) -> dict[str, Any]:
    """``connections`` that connect and send nothing: how many the server still holds after
    ``after_s``, and what ``/healthz`` on a fresh connection gets meanwhile."""
    host, port = _host_port(url)
    socks = [socket.create_connection((host, port)) for _ in range(connections)]
    try:
        time.sleep(0.5)
        during = _probe(url)
        time.sleep(after_s)
        held = sum(_still_open(s) for s in socks)
        later = _probe(url)
    finally:
        for s in socks:
            s.close()
    return {
        "connections": connections,
        "after_s": after_s,
        "held": held,
        "healthz_during": during,
        "healthz_after": later,
    }


def _still_open(s: socket.socket) -> bool:
    """Whether the server still holds ``s``: it is closed once what the server sent last (a 408,
    say) has been read and the end of the stream follows."""
    s.setblocking(False)
    try:
        while s.recv(65536):
            pass
    except BlockingIOError:
        return True  # nothing more to read, and no end: still open
    except ConnectionResetError:
        return False
    return False


def _probe(url: str) -> str:
    try:
        return str(httpx.get(f"{url}/healthz", timeout=5).status_code)
    except httpx.HTTPError as e:
        return type(e).__name__


def _host_port(url: str) -> tuple[str, int]:
    parts = urlsplit(url)
    return parts.hostname or "127.0.0.1", parts.port or 80


def stalls(limit_s: float) -> dict[str, Any]:
    proc, url = start_server(1)
    host, port = _host_port(url)
    try:
        body = held_for(
            host,
            port,
            b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b'Content-Length: 1000\r\n\r\n{"state":',
            limit_s,
        )
        headers = held_for(host, port, b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Le", limit_s)
        idle = half_open(url, 200, 12.0)
    finally:
        stop_server(proc)
    return {"body_s": body, "headers_s": headers, **idle}


# --- fuzzing ----------------------------------------------------------------------------


def fuzz(examples: int, seed: int, workers: int) -> dict[str, Any]:
    """``schemathesis run`` against the live schema, every phase but stateful, checking only for
    server errors; the case count and statuses come from its ndjson event stream."""
    proc, url = start_server(workers)
    with tempfile.TemporaryDirectory() as tmp:
        events = Path(tmp) / "events.ndjson"
        cmd = [
            "schemathesis",
            "run",
            f"{url}/openapi.json",
            "--checks",
            "not_a_server_error",
            "--max-examples",
            str(examples),
            "--seed",
            str(seed),
            "--phases",
            "examples,coverage,fuzzing",
            "--report",
            "ndjson",
            "--report-ndjson-path",
            str(events),
            "--no-color",
            # Above the longest mission budget the server allows (60 s by default).
            "--request-timeout",
            "90",
        ]
        try:
            run = subprocess.run(
                cmd, capture_output=True, text=True, cwd=tmp
            )  # its cache stays out of the tree
        finally:
            stop_server(proc)
        statuses = _statuses(events)
    return {
        "examples_per_operation": examples,
        "seed": seed,
        "exit": run.returncode,
        "cases": sum(statuses.values()),
        "statuses": dict(sorted(statuses.items())),
        "server_errors": sum(n for s, n in statuses.items() if s.startswith("5")),
        "summary": run.stdout.strip().splitlines()[-1] if run.stdout.strip() else run.stderr[-300:],
    }


def _statuses(events: Path) -> Counter[str]:
    """Response statuses of every case schemathesis sent, from its ndjson report."""
    found: Counter[str] = Counter()

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            response = node.get("response")
            if isinstance(response, dict) and isinstance(response.get("status_code"), int):
                found[str(response["status_code"])] += 1
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    for line in events.read_text().splitlines():
        walk(json.loads(line))
    return found


# --- the report -------------------------------------------------------------------------


def verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def render(results: dict[str, dict[str, Any]], command: str) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout
    lines = [
        "# The service under overload",
        "",
        f"Generated by `{f'python -m bench.overload {command}'.strip()}` — do not edit by hand. "
        f"git {commit.strip() or 'n/a'}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"{platform.platform()}, the attacking clients on the same cores as the server.",
        "",
        "| bar (issue 20) | measured | |",
        "| --- | --- | --- |",
    ]
    for key, row in ROWS.items():
        if key in results:
            lines += [row(results[key])]
    lines += ["", "## Raw figures", ""]
    lines += [f"- `{key}`: `{json.dumps(value)}`" for key, value in results.items()]
    return "\n".join(lines) + "\n"


def _memory_row(r: dict[str, Any]) -> str:
    return (
        f"| one worker under 500 MB RSS through {r['maps']} distinct {r['obstacles']}-obstacle maps "
        f"| peak {r['peak_mb']:.0f} MB (from {r['before_mb']:.0f} MB; guide cache bound "
        f"{r['cache_bound_mb']:.0f} MiB) | {verdict(r['peak_mb'] < 500)} |"
    )


def _burst_rows(r: dict[str, Any]) -> str:
    head = f"{r['missions']} missions of {r['budget_ms'] / 1e3:.0f} s at once, {r['workers']} workers"
    return "\n".join(
        [
            f"| {head}: `/healthz` p99 ≤ 100 ms | p50 {r['healthz_p50_ms']:.1f} ms, p99 "
            f"{r['healthz_p99_ms']:.1f} ms, max {r['healthz_max_ms']:.1f} ms "
            f"over {r['healthz_probes']} probes (idle, the same run: p50 {r['idle_healthz_p50_ms']:.1f} ms, "
            f"p99 {r['idle_healthz_p99_ms']:.1f} ms), failures {r['healthz_failures'] or 'none'} | "
            f"{verdict(r['healthz_p99_ms'] <= 100 and not r['healthz_failures'])} |",
            f"| {head}: every refusal a 429 within 1 s | answers {r['statuses']}; slowest 429 after "
            f"{r['refused_max_s'] * 1e3:.0f} ms | {verdict(not r['refused_max_s'] > 1.0)} |",
            f"| {head}: no admitted answer later than 1.1× its budget | slowest admitted answer "
            f"{r['admitted_max_ratio']:.3f}× its budget | {verdict(r['admitted_max_ratio'] <= 1.1)} |",
        ]
    )


def _metrics_row(r: dict[str, Any]) -> str:
    return (
        f"| `/metrics` under 100 KB after {r['requests']} invented methods "
        f"| {r['before_bytes'] / 1e3:.1f} KB "
        f"before, {r['after_bytes'] / 1e3:.1f} KB after | {verdict(r['after_bytes'] < 100_000)} |"
    )


def _stalls_rows(r: dict[str, Any]) -> str:
    return "\n".join(
        [
            f"| a stalled body dropped within 15 s | dropped after {r['body_s']:.1f} s | "
            f"{verdict(r['body_s'] <= 15)} |",
            f"| headers begun and never ended are dropped (no numeric bar) "
            f"| dropped after {r['headers_s']:.1f} s "
            f"| {verdict(r['headers_s'] <= 15)} |",
            f"| {r['connections']} connections that send nothing (no numeric bar) "
            f"| {r['held']} still held after "
            f"{r['after_s']:.0f} s; `/healthz` meanwhile: {r['healthz_during']}, after: {r['healthz_after']} "
            f"| {verdict(r['healthz_during'] == '200' and r['healthz_after'] == '200')} |",
        ]
    )


def _fuzz_row(r: dict[str, Any]) -> str:
    return (
        f"| schemathesis: 0 5xx in 5,000 cases | {r['cases']} cases ({r['examples_per_operation']} examples "
        f"per operation, seed {r['seed']}): {r['server_errors']} 5xx; statuses {r['statuses']} | "
        f"{verdict(r['server_errors'] == 0 and r['cases'] >= 5000)} |"
    )


ROWS: dict[str, Callable[[dict[str, Any]], str]] = {
    "memory": _memory_row,
    "burst": _burst_rows,
    "metrics": _metrics_row,
    "stalls": _stalls_rows,
    "fuzz": _fuzz_row,
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sections", default=",".join(ROWS), help="comma-separated, of " + ", ".join(ROWS))
    p.add_argument("--workers", type=int, default=2, help="uvicorn workers for the burst and fuzzing")
    p.add_argument("--fuzz-examples", type=int, default=100, help="schemathesis examples per operation")
    p.add_argument("--fuzz-seed", type=int, default=1)
    p.add_argument("--markdown", default=None, help="write the report here (default: print it)")
    args = p.parse_args(argv)
    results: dict[str, dict[str, Any]] = {}
    for name in args.sections.split(","):
        print(f"[overload] {name} ...", file=sys.stderr, flush=True)
        if name == "memory":
            results[name] = memory.measure(maps=16, obstacles=1200, budget_ms=10_000)
        elif name == "burst":
            results[name] = burst(missions=20, budget_ms=30_000, workers=args.workers)
        elif name == "metrics":
            results[name] = metrics_growth(3000)
        elif name == "stalls":
            results[name] = stalls(limit_s=30.0)
        elif name == "fuzz":
            results[name] = fuzz(args.fuzz_examples, args.fuzz_seed, args.workers)
        else:
            p.error(f"unknown section {name!r}")
        print(f"[overload] {name}: {json.dumps(results[name])}", file=sys.stderr, flush=True)
    command = " ".join(a for a in sys.argv[1:] if a not in ("--markdown", args.markdown))
    text = render(results, command)
    if args.markdown:
        Path(args.markdown).write_text(text)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
