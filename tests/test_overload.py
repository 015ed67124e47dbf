"""The service under overload and hostile clients (issue 20): bounded metrics labels, the key
checked before the body, client errors as 4xx, request ids and the JSON access log, admission
control (429 at once, budgets that end in the queue, slots held by abandoned solves), answers
built off the event loop, a body read timeout, the viewer's security headers and the guide
cache's bound in bytes.

No test here measures speed: a request refused "at once" is refused while every slot is held
by a solve that the test itself keeps blocked, so it cannot have waited for one."""

from __future__ import annotations

import asyncio
import json
import logging
import os
import re
import socket
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any
from urllib.parse import urlsplit

import httpx
import pytest
import uavplan
from fastapi.testclient import TestClient
from uavplan import scenarios
from uavplan.service import app as app_module
from uavplan.service import schemas
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.load import start_server, stop_server

PAPER = scenarios.paper_random(1)
BASE = {
    "state": {"position": PAPER["start"], "time": 0.0},
    "goal": PAPER["goal"],
    "static_obstacles": PAPER["static_obstacles"][:10],
}


@pytest.fixture(autouse=True, scope="module")
def _hermetic_settings() -> Iterator[None]:
    with pytest.MonkeyPatch.context() as mp:
        for name in list(os.environ):
            if name.startswith("UAVPLAN_"):
                mp.delenv(name)
        yield


def _detail(r: httpx.Response) -> dict[str, Any]:
    assert r.headers["content-type"].startswith("application/json"), r.text
    return r.json()["detail"][0]


# --- #4 bounded metrics labels ------------------------------------------------------------


def _series(text: str, name: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(name + "{")]


def test_invented_methods_and_paths_do_not_grow_the_metrics() -> None:
    with TestClient(create_app(Settings())) as c:
        for i in range(300):
            c.request(f"BREW{i}", "/plan")
            c.get(f"/nowhere/{i}")
        text = c.get("/metrics").text
    series = _series(text, "uavplan_http_requests_total")
    assert not any("BREW" in s or "/nowhere/" in s for s in series), series
    assert 'uavplan_http_requests_total{route="/plan",method="other",status="405"} 300.0' in series
    assert 'uavplan_http_requests_total{route="other",method="GET",status="404"} 300.0' in series
    # 600 requests of 600 kinds: a handful of series (one per route, method class and status).
    assert len(series) <= 4, series


# --- #9 auth before the body, #8 #10 #11 client errors ------------------------------------


@pytest.mark.parametrize("body", [b"{not json", b'{"state": [', b"\xff\xfe"])
def test_the_key_is_checked_before_the_body_is_parsed(body: bytes) -> None:
    json_body = {"content-type": "application/json"}
    with TestClient(create_app(Settings(api_key="k"))) as c:
        r = c.post("/plan", content=body, headers=json_body)
        assert r.status_code == 401 and _detail(r)["field"] == "X-API-Key", r.text
        # With the key the same body is judged on its content.
        r = c.post("/plan", content=body, headers={**json_body, "X-API-Key": "k"})
        assert r.status_code == 422 and _detail(r)["field"] == "body", r.text
        text = c.get("/metrics", headers={"X-API-Key": "k"}).text
    # Refused before routing, the 401 is still counted under its route, not under its path.
    assert 'uavplan_http_requests_total{route="/plan",method="POST",status="401"} 1.0' in text


def test_goal_at_the_start_is_a_422_naming_goal() -> None:
    with TestClient(create_app(Settings())) as c:
        r = c.post("/plan", json={**BASE, "goal": PAPER["start"]})
    assert r.status_code == 422 and _detail(r)["field"] == "goal", r.text
    assert "state.position" in _detail(r)["reason"]


def test_a_whole_number_written_as_a_float_is_an_integer() -> None:
    with TestClient(create_app(Settings())) as c:
        spec = c.get("/openapi.json").json()
        assert spec["components"]["schemas"]["PlanRequest"]["properties"]["segments"]["type"] == "integer"
        r = c.post("/plan", json={**BASE, "segments": 2.0, "viability_tail": 0.0})
        assert r.status_code == 200, r.text
        assert len(r.json()["segments"]) == 2
        # Only whole numbers: a fraction, a string or a boolean is still refused, naming the field.
        for value in (2.5, "2", True):
            r = c.post("/plan", json={**BASE, "segments": value})
            assert r.status_code == 422 and _detail(r)["field"] == "segments", (value, r.text)


# --- #12 request ids and the access log -----------------------------------------------------


@pytest.fixture
def access_lines() -> Iterator[list[dict[str, Any]]]:
    lines: list[dict[str, Any]] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            lines.append(json.loads(record.getMessage()))

    handler = Keep()
    logger = logging.getLogger("uavplan.access")
    logger.addHandler(handler)
    try:
        yield lines
    finally:
        logger.removeHandler(handler)


def test_request_ids_are_echoed_or_made_and_each_request_logs_one_json_line(
    access_lines: list[dict[str, Any]],
) -> None:
    with TestClient(create_app(Settings())) as c:
        mine = c.post("/plan", json=BASE, headers={"X-Request-ID": "fleet-7.window:42"})
        made = c.get("/healthz")
        hostile = c.get("/healthz", headers={"X-Request-ID": "x" * 500})
        bad = c.post("/plan", json={**BASE, "goal": "nowhere"})
    assert mine.status_code == 200 and mine.headers["X-Request-ID"] == "fleet-7.window:42"
    assert re.fullmatch(r"[0-9a-f]{32}", made.headers["X-Request-ID"])
    assert re.fullmatch(r"[0-9a-f]{32}", hostile.headers["X-Request-ID"])
    assert bad.headers["X-Request-ID"] != made.headers["X-Request-ID"]
    assert [line["request_id"] for line in access_lines] == [
        "fleet-7.window:42",
        made.headers["X-Request-ID"],
        hostile.headers["X-Request-ID"],
        bad.headers["X-Request-ID"],
    ]
    plan = access_lines[0]
    assert (plan["method"], plan["path"], plan["route"], plan["status"]) == ("POST", "/plan", "/plan", 200)
    assert plan["kind"] == "window" and plan["outcome"] == "ok"
    assert plan["duration_ms"] >= plan["solve_ms"] > 0 and plan["queue_ms"] >= 0
    assert access_lines[3]["status"] == 422 and "outcome" not in access_lines[3]
    assert "queue;dur=" in mine.headers["Server-Timing"] and "solve;dur=" in mine.headers["Server-Timing"]


# --- #2 #13 admission control ---------------------------------------------------------------


class Blocked:
    """A stand-in planner whose calls wait until the test releases them."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.calls = 0
        self.threads: list[str] = []

    def __call__(self, *_: Any, **__: Any) -> Any:
        self.calls += 1
        self.threads.append(threading.current_thread().name)
        assert self.release.wait(60), "the test never released the planner"
        return _Answer()


class _Answer:
    """A result whose ``to_dict`` records the thread that builds the JSON answer."""

    built_on: list[str] = []

    def to_dict(self) -> dict[str, Any]:
        _Answer.built_on.append(threading.current_thread().name)
        return {"status": "ok", "segments": [], "commit": 0, "reached_goal": False}


def _until(condition: Callable[[], bool]) -> None:
    """Waits (bounded) for the server to reach a state; synchronisation, not a timing check."""
    for _ in range(2000):
        if condition():
            return
        time.sleep(0.005)
    raise AssertionError("the server never reached the expected state")


@pytest.fixture
def blocked(monkeypatch: pytest.MonkeyPatch) -> Iterator[Blocked]:
    stub = Blocked()
    monkeypatch.setattr(uavplan, "plan_window", stub)
    yield stub
    stub.release.set()


def test_a_burst_beyond_the_slots_and_queue_is_refused_at_once_with_retry_after(blocked: Blocked) -> None:
    app = create_app(Settings(solver_threads=1, solver_queue=1, retry_after_s=3))
    pool = app.state.solver_pool
    with TestClient(app) as c, ThreadPoolExecutor(4) as clients:
        running = clients.submit(c.post, "/plan", json={**BASE, "time_budget_ms": 10_000})
        _until(lambda: pool.running() == 1)
        queued = clients.submit(c.post, "/plan", json={**BASE, "time_budget_ms": 10_000})
        _until(lambda: pool.queued() == 1)
        # Every slot is held and the queue is full: refused while the planner is still blocked.
        for path, body in (("/plan", BASE), ("/missions", PAPER)):
            r = c.post(path, json=body)
            assert r.status_code == 429 and r.headers["Retry-After"] == "3", r.text
            assert r.headers["Connection"] == "close"
            assert "busy" in _detail(r)["reason"]
        assert blocked.calls == 1 and not blocked.release.is_set()
        # Liveness and readiness do not wait for a solver.
        assert c.get("/healthz").status_code == 200
        ready = c.get("/readyz")
        assert ready.status_code == 200 and (ready.json()["solving"], ready.json()["queued"]) == (1, 1)
        metrics = c.get("/metrics").text
        assert "uavplan_solver_running 1.0" in metrics and "uavplan_solver_queued 1.0" in metrics
        blocked.release.set()
        assert running.result().status_code == 200 and queued.result().status_code == 200
    assert blocked.calls == 2


def test_a_refused_request_is_refused_before_its_body_is_validated(
    blocked: Blocked, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The seat is taken on arrival: beyond the slots and queue a request costs no validation
    (a burst of large bodies is refused quickly), and a bad body that finds no seat is a 429, its
    422 coming once it is let in."""
    validated: list[str] = []
    validate = schemas.PlanRequest.model_validate

    def recording(cls: type[Any], value: Any, **kwargs: Any) -> Any:
        validated.append("plan")
        return validate(value, **kwargs)

    app = create_app(Settings(solver_threads=1, solver_queue=0))
    pool = app.state.solver_pool
    with TestClient(app) as c, ThreadPoolExecutor(1) as clients:
        running = clients.submit(c.post, "/plan", json={**BASE, "time_budget_ms": 10_000})
        _until(lambda: pool.running() == 1)
        monkeypatch.setattr(schemas.PlanRequest, "model_validate", classmethod(recording))
        bad = {**BASE, "goal": "nowhere"}
        r = c.post("/plan", json=bad)
        assert r.status_code == 429 and validated == [], r.text
        blocked.release.set()
        assert running.result().status_code == 200
        r = c.post("/plan", json=bad)
        assert r.status_code == 422 and _detail(r)["field"] == "goal" and validated == ["plan"], r.text
        assert pool.queued() == pool.running() == 0  # the refused body gave its seat back


def test_a_budget_that_ends_in_the_queue_is_answered_when_it_ends(blocked: Blocked) -> None:
    app = create_app(Settings(solver_threads=1, solver_queue=1))
    pool = app.state.solver_pool
    with TestClient(app) as c, ThreadPoolExecutor(2) as clients:
        running = clients.submit(c.post, "/plan", json={**BASE, "time_budget_ms": 10_000})
        _until(lambda: pool.running() == 1)
        r = c.post("/plan", json={**BASE, "time_budget_ms": 50})
        # Answered while the slot is still held: it did not wait for the slot past its budget.
        assert not blocked.release.is_set()
        assert r.status_code == 503 and r.headers["Retry-After"] == "1", r.text
        assert _detail(r)["field"] == "time_budget_ms" and "solver slot" in _detail(r)["reason"]
        assert pool.queued() == 0  # taken off the queue, never run
        blocked.release.set()
        assert running.result().status_code == 200
    assert blocked.calls == 1


def test_an_abandoned_solve_keeps_its_slot_until_it_returns(
    blocked: Blocked, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(app_module, "GUARD_SLACK_S", 0.05)
    app = create_app(Settings(solver_threads=1, solver_queue=0))
    pool = app.state.solver_pool
    with TestClient(app) as c:
        r = c.post("/plan", json={**BASE, "time_budget_ms": 1})
        assert r.status_code == 503 and "did not answer" in _detail(r)["reason"], r.text
        # The backstop answered, but the solve still runs and still holds the only slot.
        assert pool.running() == 1
        assert c.post("/plan", json=BASE).status_code == 429
        assert blocked.calls == 1
        blocked.release.set()
        _until(lambda: pool.running() == 0)
        assert c.post("/plan", json=BASE).status_code == 200
    assert blocked.calls == 2


# --- #3 answers built off the event loop ---------------------------------------------------


def test_solving_and_building_the_answer_run_on_a_solver_thread(
    blocked: Blocked, monkeypatch: pytest.MonkeyPatch
) -> None:
    rendered_on: list[str] = []
    render = app_module.PlanJSONResponse.render

    def recording_render(self: app_module.PlanJSONResponse, content: Any) -> bytes:
        rendered_on.append(threading.current_thread().name)
        return render(self, content)

    monkeypatch.setattr(app_module.PlanJSONResponse, "render", recording_render)
    _Answer.built_on.clear()
    blocked.release.set()
    with TestClient(create_app(Settings(solver_threads=1))) as c:
        assert c.post("/plan", json=BASE).status_code == 200
    assert blocked.threads == _Answer.built_on == rendered_on[:1]
    assert blocked.threads[0].startswith("uavplan-solver")


def _on_event_loop() -> bool:
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return False
    return True


@pytest.mark.parametrize(
    ("path", "model"),
    [
        ("/plan", schemas.PlanRequest),
        ("/plan/batch", schemas.PlanBatchRequest),
        ("/missions", schemas.MissionRequest),
        ("/fleet/plan", schemas.FleetPlanRequest),
        ("/fleet/missions", schemas.FleetMissionRequest),
    ],
)
def test_request_bodies_are_validated_off_the_event_loop(
    path: str, model: type[Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A large body takes milliseconds to validate; on the loop a burst of them would hold up
    ``/healthz``. Validation still answers a bad field with a 422 naming it."""
    on_loop: list[bool] = []
    validate = model.model_validate

    def recording(cls: type[Any], value: Any, **kwargs: Any) -> Any:
        on_loop.append(_on_event_loop())
        return validate(value, **kwargs)

    monkeypatch.setattr(model, "model_validate", classmethod(recording))
    with TestClient(create_app(Settings())) as c:
        r = c.post(path, json={"time_budget_ms": -1})
    assert r.status_code == 422, r.text
    assert "time_budget_ms" in [d["field"] for d in r.json()["detail"]], r.text
    assert on_loop == [False]


# --- #14 the viewer's security headers -------------------------------------------------------


def test_the_viewer_sends_security_headers_and_the_docs_still_load() -> None:
    with TestClient(create_app(Settings())) as c:
        for path in ("/", "/static/viewer.js", "/static/viewer.css"):
            r = c.get(path)
            assert r.status_code == 200, path
            csp = r.headers["Content-Security-Policy"]
            assert (
                "default-src 'none'" in csp and "script-src 'self'" in csp and "frame-ancestors 'none'" in csp
            )
            assert r.headers["X-Content-Type-Options"] == "nosniff" and r.headers["X-Frame-Options"] == "DENY"
        # Swagger UI loads its script from a CDN: the viewer's policy is not sent there.
        assert "Content-Security-Policy" not in c.get("/docs").headers


# --- #1 the guide cache's bound ------------------------------------------------------------


def _far_field(k: int, n: int) -> list[dict[str, Any]]:
    """``n`` circles off the flight (distinct per ``k``): they shape the guide, not the window."""
    return [
        {
            "center": [300 + 10 * k + 600 * ((i * 0.618034) % 1), 300 + 600 * ((i * 0.754878) % 1)],
            "radius": 2.0,
        }
        for i in range(n)
    ]


def test_the_guide_cache_holds_no_more_bytes_than_its_bound() -> None:
    body = {"state": {"position": [0, 0], "velocity": [9, 9]}, "goal": [100, 100]}
    sizer = uavplan.Planner()
    uavplan.plan_window(**body, static_obstacles=_far_field(0, 150), planner=sizer)
    one = sizer.guide_bytes_held
    assert sizer.guides_held == 1 and one > 0
    bound = one * 5 // 2  # room for two such guides, not three
    planner = uavplan.Planner(guide_cache_max_bytes=bound)
    for k in range(5):
        uavplan.plan_window(**body, static_obstacles=_far_field(k, 150), planner=planner)
        assert planner.guide_bytes_held <= bound
    assert planner.guides_held == 2  # a count of 16 alone would have kept all five


def test_the_service_bounds_its_guide_cache_by_the_setting_and_reports_it() -> None:
    # A 150-circle guide holds a few MB: 8 MB keeps two of the three maps sent, not all three.
    with TestClient(create_app(Settings(guide_cache_max_bytes=8_000_000))) as c:
        for k in range(3):
            req = {**BASE, "static_obstacles": _far_field(k, 150), "time_budget_ms": 5000}
            assert c.post("/plan", json=req).status_code == 200
        text = c.get("/metrics").text
    values = {
        line.split(" ")[0]: float(line.split(" ")[1])
        for line in text.splitlines()
        if line.startswith("uavplan_guide")
    }
    assert values["uavplan_guide_cache_max_bytes"] == 8_000_000
    assert 0 < values["uavplan_guide_cache_bytes"] <= 8_000_000
    assert values["uavplan_guide_cache_guides"] == 2


# --- #7 slow clients (a real uvicorn) -------------------------------------------------------


def _serve(settings: dict[str, str]) -> Iterator[tuple[str, int]]:
    """A real ``uavplan serve`` (one worker) with ``settings`` in its environment, as its host and port."""
    proc, url = start_server(1, settings)
    try:
        parts = urlsplit(url)
        yield parts.hostname or "127.0.0.1", parts.port or 80
    finally:
        stop_server(proc)


@pytest.fixture
def server() -> Iterator[tuple[str, int]]:
    """Short body and head deadlines, so a stalled client is dropped soon."""
    yield from _serve({"UAVPLAN_BODY_TIMEOUT_S": "1", "UAVPLAN_HEADER_TIMEOUT_S": "1"})


@pytest.fixture
def capped_server() -> Iterator[tuple[str, int]]:
    """A connection cap of 4, and a head deadline long enough that idle connections stay."""
    yield from _serve({"UAVPLAN_LIMIT_CONCURRENCY": "4", "UAVPLAN_HEADER_TIMEOUT_S": "600"})


def _read_all(sock: socket.socket) -> bytes:
    out = b""
    while chunk := sock.recv(65536):
        out += chunk
    return out


def test_a_stalled_body_is_answered_408_and_dropped(server: tuple[str, int]) -> None:
    with socket.create_connection(server, timeout=30) as sock:
        head = b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        head += b"Content-Length: 1000\r\n\r\n"
        sock.sendall(head + b'{"state":')
        # The client stalls; the server answers and closes (recv ends) while it still stalls.
        answer = _read_all(sock)
    assert answer.startswith(b"HTTP/1.1 408"), answer[:200]
    assert b'"field":"body"' in answer


@pytest.mark.parametrize(
    "sent",
    [b"", b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Le"],
    ids=["nothing", "half-a-header"],
)
def test_a_stalled_request_head_is_answered_408_and_dropped(server: tuple[str, int], sent: bytes) -> None:
    with socket.create_connection(server, timeout=30) as sock:
        sock.sendall(sent)
        answer = _read_all(sock)  # ends when the server closes the connection
    assert answer.startswith(b"HTTP/1.1 408"), answer[:200]


def test_a_kept_alive_connection_gets_a_fresh_head_deadline_per_request(server: tuple[str, int]) -> None:
    """The deadline covers one head, not the connection's life: requests on one connection
    each get their answer, and the next head begun and never finished is dropped with 408."""
    with socket.create_connection(server, timeout=30) as sock:
        for _ in range(2):
            sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            assert _read_response(sock).startswith(b"HTTP/1.1 200")
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHo")
        assert _read_all(sock).startswith(b"HTTP/1.1 408")


def _read_response(sock: socket.socket) -> bytes:
    """One answer with a ``content-length`` off a kept-alive connection."""
    out = b""
    while b"\r\n\r\n" not in out:
        out += sock.recv(65536)
    head, _, body = out.partition(b"\r\n\r\n")
    length = int(re.search(rb"content-length: *(\d+)", head, re.I).group(1))  # type: ignore[union-attr]
    while len(body) < length:
        body += sock.recv(65536)
    return head + b"\r\n\r\n" + body


def test_connections_beyond_the_cap_are_refused(capped_server: tuple[str, int]) -> None:
    # 4 idle connections fill the cap of 4; the next request is refused by uvicorn (503).
    idle = [socket.create_connection(capped_server, timeout=30) for _ in range(4)]
    try:
        r = httpx.get(f"http://{capped_server[0]}:{capped_server[1]}/healthz", timeout=30)
        assert r.status_code == 503
    finally:
        for s in idle:
            s.close()


# --- #3 bounded mission answers --------------------------------------------------------------


def test_mission_answers_are_bounded_by_the_window_cap() -> None:
    # The paper field's 141 m take at least 10 windows of 15 m (its mission flies 13).
    with TestClient(create_app(Settings(max_mission_windows=10))) as c:
        r = c.post("/missions", json={**PAPER, "max_steps": 11})
        assert r.status_code == 422 and _detail(r)["field"] == "max_steps", r.text
        assert "at most 10" in _detail(r)["reason"]
        # With segments of at most 12 m no 10 windows can arrive: refused before planning.
        far = {**PAPER, "goal": [PAPER["start"][0] + 100.0, PAPER["start"][1] + 100.0]}
        r = c.post("/missions", json={**far, "static_obstacles": [], "limits": {"max_length": 12.0}})
        assert r.status_code == 422 and "at least 12 windows" in _detail(r)["reason"], r.text
        # Without max_steps the mission stops at the cap and says so.
        r = c.post("/missions", json={**PAPER, "time_budget_ms": 20_000})
        assert r.status_code == 200, r.text
        doc = r.json()
        assert doc["status"] == "step_budget_exhausted" and len(doc["windows"]) == 10
