"""A small Prometheus registry: counters and histograms in the text format.

No dependency on ``prometheus_client``. Each uvicorn worker process keeps its
own numbers (a scrape sees one worker); use one worker per port, or sum over
the ``worker`` label (the process id) of several scrapes.
"""

from __future__ import annotations

import bisect
import os
import threading
import time
from collections.abc import Callable, Sequence

from starlette.types import ASGIApp, Message, Receive, Scope, Send

CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"

#: The ``method`` label's values; any other method a client invents is counted as ``OTHER``, so
#: that clients cannot grow the label set (and ``/metrics``) without bound.
KNOWN_METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
#: The ``method`` or ``route`` label of anything outside the fixed sets.
OTHER = "other"

LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0)


def _labels(names: Sequence[str], values: Sequence[str]) -> str:
    if not names:
        return ""
    esc = (v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") for v in values)
    return "{" + ",".join(f'{n}="{v}"' for n, v in zip(names, esc, strict=True)) + "}"


def _num(x: float) -> str:
    return "+Inf" if x == float("inf") else repr(float(x))


class Counter:
    def __init__(self, name: str, help_: str, labels: Sequence[str] = ()) -> None:
        self.name, self.help, self.labels = name, help_, tuple(labels)
        self._values: dict[tuple[str, ...], float] = {}
        self._lock = threading.Lock()

    def inc(self, *label_values: str, amount: float = 1.0) -> None:
        with self._lock:
            self._values[label_values] = self._values.get(label_values, 0.0) + amount

    def value(self, *label_values: str) -> float:
        return self._values.get(label_values, 0.0)

    def render(self) -> list[str]:
        out = [f"# HELP {self.name} {self.help}", f"# TYPE {self.name} counter"]
        with self._lock:
            for key, v in sorted(self._values.items()):
                out.append(f"{self.name}{_labels(self.labels, key)} {_num(v)}")
        return out


class Histogram:
    def __init__(
        self, name: str, help_: str, labels: Sequence[str] = (), buckets: Sequence[float] = LATENCY_BUCKETS
    ) -> None:
        self.name, self.help, self.labels = name, help_, tuple(labels)
        self.buckets = tuple(sorted(buckets))
        self._data: dict[tuple[str, ...], list[float]] = {}  # bucket counts..., sum, count
        self._lock = threading.Lock()

    def observe(self, value: float, *label_values: str) -> None:
        i = bisect.bisect_left(self.buckets, value)
        with self._lock:
            d = self._data.setdefault(label_values, [0.0] * (len(self.buckets) + 2))
            if i < len(self.buckets):
                d[i] += 1
            d[-2] += value
            d[-1] += 1

    def count(self, *label_values: str) -> float:
        d = self._data.get(label_values)
        return d[-1] if d else 0.0

    def render(self) -> list[str]:
        out = [f"# HELP {self.name} {self.help}", f"# TYPE {self.name} histogram"]
        names = (*self.labels, "le")
        with self._lock:
            for key, d in sorted(self._data.items()):
                running = 0.0
                for b, c in zip(self.buckets, d, strict=False):
                    running += c
                    out.append(f"{self.name}_bucket{_labels(names, (*key, _num(b)))} {_num(running)}")
                out.append(f"{self.name}_bucket{_labels(names, (*key, '+Inf'))} {_num(d[-1])}")
                out.append(f"{self.name}_sum{_labels(self.labels, key)} {_num(d[-2])}")
                out.append(f"{self.name}_count{_labels(self.labels, key)} {_num(d[-1])}")
        return out


class Registry:
    """The service's metrics."""

    def __init__(self) -> None:
        self.requests = Counter(
            "uavplan_http_requests_total",
            "HTTP requests by route, method and status.",
            ("route", "method", "status"),
        )
        self.latency = Histogram(
            "uavplan_http_request_duration_seconds",
            "HTTP request latency by route, method and status.",
            ("route", "method", "status"),
        )
        self.solve = Histogram(
            "uavplan_planner_solve_seconds",
            "Planner wall time per call by kind and outcome.",
            ("kind", "outcome"),
        )
        self.queued = Histogram(
            "uavplan_solver_queue_seconds",
            "Time a request waited for a solver slot, by kind.",
            ("kind",),
        )
        self.in_flight = 0
        self.started = time.time()
        self._gauges: list[tuple[str, str, Callable[[], float]]] = []

    def gauge(self, name: str, help_: str, read: Callable[[], float]) -> None:
        """A gauge without labels, read when ``/metrics`` is rendered."""
        self._gauges.append((name, help_, read))

    def _render_gauges(self) -> list[str]:
        out = []
        for name, help_, read in self._gauges:
            out += [f"# HELP {name} {help_}", f"# TYPE {name} gauge", f"{name} {_num(read())}"]
        return out

    def render(self) -> str:
        lines = [
            *self.requests.render(),
            *self.latency.render(),
            *self.solve.render(),
            *self.queued.render(),
            *self._render_gauges(),
            "# HELP uavplan_http_requests_in_flight HTTP requests being served.",
            "# TYPE uavplan_http_requests_in_flight gauge",
            f"uavplan_http_requests_in_flight {self.in_flight}",
            "# HELP uavplan_process_start_time_seconds Start time of this worker, Unix seconds.",
            "# TYPE uavplan_process_start_time_seconds gauge",
            f'uavplan_process_start_time_seconds{{worker="{os.getpid()}"}} {self.started}',
        ]
        return "\n".join(lines) + "\n"


def method_label(method: str) -> str:
    """``method`` if it is a standard HTTP method, else ``OTHER``."""
    return method if method in KNOWN_METHODS else OTHER


def route_label(scope: Scope) -> str:
    """The matched route's template (a fixed set: the application's routes), else ``OTHER``.

    Requests that never reach a route (401 from the key gate, 404, 413) count under ``OTHER``
    unless a route matched: the raw path is the client's and would make the label unbounded."""
    route = scope.get("route")
    return getattr(route, "path", None) or OTHER


class MetricsMiddleware:
    """Counts every HTTP request and times it, labelled by route template, method and status, each
    from a bounded set (unauthenticated requests too: their 401s show who is knocking, in one series
    per route)."""

    def __init__(self, app: ASGIApp, registry: Registry) -> None:
        self.app = app
        self.registry = registry

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        status = {"code": 500}

        async def send_wrapper(message: Message) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
            await send(message)

        reg = self.registry
        reg.in_flight += 1
        t0 = time.perf_counter()
        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            reg.in_flight -= 1
            labels = (route_label(scope), method_label(scope.get("method", "")), str(status["code"]))
            reg.requests.inc(*labels)
            reg.latency.observe(time.perf_counter() - t0, *labels)
