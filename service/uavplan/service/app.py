"""The planning service: FastAPI ``POST /plan``, ``POST /missions``, health and metrics.

Run it with ``uavplan serve`` or ``uvicorn uavplan.service.app:app``. Settings
come from ``UAVPLAN_*`` environment variables (see :mod:`.settings`).

Answers
-------
* ``POST /plan`` → 200 with the core's window document (``status`` "ok",
  "deadline" = the time budget cut the multi-start short and this is the best
  feasible plan found by then, or "continue" = no new plan, but the request's
  ``warm_start`` and ``warm_start_backup`` still verify and come back to fly
  on). Every plan carries its verified ``backup`` (a way to hold). When no plan
  clears every obstacle within the limits the answer is still 200, with
  ``status: "infeasible"``, empty ``segments``, ``commit: 0`` and ``reason``.
  When the time budget runs out before *any* feasible plan is found (and there
  is nothing to continue on) → 422 naming ``time_budget_ms``: the client's budget
  was too small (a 5xx would invite proxies to retry it). ``goal`` equal to
  ``state.position`` → 422 naming ``goal``.
* ``POST /missions`` → 200 with the core's mission document; its ``status`` is
  "reached_goal", "holding" (left on its verified ``backup``), "no_safe_plan",
  "step_budget_exhausted" or "deadline" (partial mission, ``reason`` says why).
* Both take an optional ``samples_hz`` and then add ``samples`` (t, position,
  velocity, heading) of the returned segments: the window's plan (never its
  ``tail``, which is not flown), or the mission's whole committed path. More
  than ``schemas.MAX_SAMPLES`` (100 000) is a 422
  naming ``samples_hz`` (for a mission, before planning when even the straight
  line from start to goal would give too many, otherwise once its length is known).
* ``GET /scenarios/{kind}?seed=&objective=&variant=`` → 200 with a generated scenario
  document, the core's own (``uavplan.scenarios.generate``): the paper's random field or a
  dense field by ``seed``, or Figure 9 or 10 by ``variant``. Bad parameters → 422 naming them.
* Every error is ``{"detail": [{"field": ..., "reason": ...}, ...]}``: 401 (API
  key, checked before the body is read), 404/405, 408 (body not sent in time),
  413 (body too large), 422 (validation, including a start or goal inside an
  obstacle: ``{"field": "state.position", "reason": "lies inside
  static_obstacles[3]"}``, and a budget too small to plan), 429 with
  ``Retry-After`` and ``Connection: close`` (every solver slot busy and the queue
  full: refused at once, before the body is parsed),
  503 with ``Retry-After`` (the budget ran out waiting in the queue, or the
  planner outlived its backstop), 500 (a bug; no trace).
* Load: each worker solves ``UAVPLAN_SOLVER_THREADS`` requests at once and lets
  ``UAVPLAN_SOLVER_QUEUE`` wait; a budget counts from the request's arrival, and
  bodies are parsed and validated on a worker thread (:mod:`.bodies`). The
  ``Server-Timing`` header of a planned answer says the time queued and solving
  (``queue``, ``solve``, ms). ``/healthz`` and ``/readyz`` never wait for a
  solver: readiness means the planner has answered its self-check and the
  worker serves, not that it is idle. Each answer echoes ``X-Request-ID`` (the
  client's, or a new one), and each request writes one JSON line to the
  ``uavplan.access`` log.
"""

from __future__ import annotations

import logging
import math
import re
import time
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager
from typing import Annotated, Any, TypeVar

import anyio
import anyio.to_thread
import orjson
from fastapi import Depends, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, PlainTextResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import uavplan
from uavplan import DeadlineError, InfeasibleError, InvalidInputError, PlanningError, scenarios
from uavplan.service import schemas
from uavplan.service.admission import Abandoned, BudgetSpentQueueing, Overloaded, Seat, SolverPool, Timing
from uavplan.service.auth import ApiKeyGate, key_dependency, protected_routes
from uavplan.service.bodies import documented, parsed, register_schemas
from uavplan.service.errors import ApiError, error_body
from uavplan.service.metrics import CONTENT_TYPE, MetricsMiddleware, Registry
from uavplan.service.requestlog import RequestLog, ensure_handler
from uavplan.service.settings import Settings
from uavplan.service.viewer import mount_viewer

log = logging.getLogger("uavplan.service")

T = TypeVar("T")
#: A planning route's response type.
R = TypeVar("R", bound=Response)

#: Slack added to a time budget before a request is abandoned (the core
#: normally returns within its budget; this is the never-hang backstop).
GUARD_FACTOR = 2.0
GUARD_SLACK_S = 5.0
#: A deadline answer after this share of the budget went to queueing is the server's doing
#: (503 with Retry-After), not a budget too small (422).
QUEUED_SHARE_FOR_503 = 0.5


def _error(
    status: int, field: str | None, reason: str, headers: dict[str, str] | None = None
) -> JSONResponse:
    return PlanJSONResponse(error_body([(field, reason)]), status_code=status, headers=headers)


def render_json(content: Any) -> bytes:
    """``content`` as compact UTF-8 JSON, rendered by orjson: every NaN or infinity becomes null
    (JSON has neither), and numpy values are written as numbers."""
    return orjson.dumps(content, option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS)


class PlanJSONResponse(JSONResponse):
    """JSON that never fails on a stray NaN or infinity: such a number becomes null."""

    def render(self, content: Any) -> bytes:
        return render_json(content)


def core_field(field: str) -> str:
    """The core's field path (``static_obstacles[3].radius``) in the service's dotted form."""
    return re.sub(r"\[(\d+)\]", r".\1", field)


def _loc(loc: tuple[Any, ...]) -> str:
    """A validation error's field: ``limits.min_length`` for the body, ``seed`` for a query parameter."""
    parts = [str(p) for p in loc]
    if parts and parts[0] in ("body", "path", "query"):
        parts = parts[1:]
    return ".".join(parts) or "body"


def _reason(err: dict[str, Any]) -> str:
    msg = str(err.get("msg", "invalid"))
    return msg.removeprefix("Value error, ")


class BodySizeLimit:
    """Rejects request bodies over ``max_bytes`` with 413, whether or not Content-Length is sent, and
    bodies not complete within ``timeout_s`` with 408 (a client that promises a body and stalls holds
    no worker for long). Every body is read here, before the routes see it."""

    def __init__(self, app: ASGIApp, max_bytes: int, timeout_s: float) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.timeout_s = timeout_s

    async def _reject(self, scope: Scope, send: Send, status: int, reason: str) -> None:
        body = error_body([("body", reason)])
        await JSONResponse(body, status_code=status, headers={"Connection": "close"})(
            scope, _no_receive, send
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        too_large = f"request body exceeds {self.max_bytes} bytes"
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes:
                    await self._reject(scope, send, 413, too_large)
                    return
        chunks: list[bytes] = []
        total = 0
        with anyio.move_on_after(self.timeout_s) as reading:
            while True:
                message = await receive()
                if message["type"] != "http.request":
                    return  # client went away
                chunk = message.get("body", b"")
                total += len(chunk)
                if total > self.max_bytes:
                    await self._reject(scope, send, 413, too_large)
                    return
                chunks.append(chunk)
                if not message.get("more_body", False):
                    break
        if reading.cancelled_caught:
            await self._reject(scope, send, 408, f"request body not complete within {self.timeout_s:g} s")
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _no_receive() -> Message:  # pragma: no cover - responses never read
    return {"type": "http.disconnect"}


def _reraise_base(fn: Callable[[float], T]) -> Callable[[float], T]:
    """A Rust panic surfaces as a BaseException; make it an ordinary one (→ 500)."""

    def run(budget_ms: float) -> T:
        try:
            return fn(budget_ms)
        except Exception:
            raise
        except (KeyboardInterrupt, SystemExit, GeneratorExit):
            raise
        except BaseException as e:  # noqa: B036 - pyo3 PanicException
            raise RuntimeError(f"planner panic: {e}") from None

    return run


def _outcome(e: BaseException | None) -> str:
    """The ``outcome`` label of a solve that ended with ``e`` (None: it answered)."""
    kinds: list[tuple[type[BaseException], str]] = [
        (Overloaded, "rejected"),
        (BudgetSpentQueueing, "queue_timeout"),
        (Abandoned, "abandoned"),
        (InvalidInputError, "invalid"),
        (InfeasibleError, "infeasible"),
        (DeadlineError, "deadline"),
        (PlanningError, "solver_error"),
    ]
    if e is None:
        return "ok"
    return next((name for kind, name in kinds if isinstance(e, kind)), "error")


def _server_timing(timing: Timing) -> str:
    return f"queue;dur={timing.queued_s * 1e3:.1f}, solve;dur={timing.solved_s * 1e3:.1f}"


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new service application with its own settings, solver pool and metrics."""
    settings = settings or Settings()
    # This application's planner handle: its guide cache lives and dies with the app.
    planner = uavplan.Planner(guide_cache_max_bytes=settings.guide_cache_max_bytes)
    pool = SolverPool(settings.solver_threads, settings.solver_queue)
    registry = Registry()
    registry.gauge("uavplan_solver_slots", "Solver threads of this worker.", lambda: pool.slots)
    registry.gauge(
        "uavplan_solver_queue_limit", "Requests that may wait for a solver slot.", lambda: pool.queue
    )
    registry.gauge("uavplan_solver_running", "Solves running now (abandoned ones too).", pool.running)
    registry.gauge("uavplan_solver_queued", "Requests waiting for a solver slot.", pool.queued)
    registry.gauge(
        "uavplan_guide_cache_max_bytes",
        "Bound on the guide cache's memory.",
        lambda: planner.guide_cache_max_bytes,
    )
    registry.gauge(
        "uavplan_guide_cache_bytes", "Memory the guide cache holds now.", lambda: planner.guide_bytes_held
    )
    registry.gauge(
        "uavplan_guide_cache_guides", "Guides the guide cache holds now.", lambda: planner.guides_held
    )
    ensure_handler()

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        pool.shutdown()

    app = FastAPI(
        title="uavplan",
        version=getattr(uavplan._core, "__version__", "0"),
        summary="Receding-horizon UAV path planning on quadratic Bézier segments",
        description=__doc__,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.metrics = registry
    app.state.solver_pool = pool

    # --- errors ------------------------------------------------------------

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        items: list[tuple[str | None, str]] = [
            ("body", f"invalid JSON: {e.get('ctx', {}).get('error', 'decode error')}")
            if e.get("type") == "json_invalid"
            else (_loc(tuple(e.get("loc", ()))), _reason(e))
            for e in exc.errors()
        ]
        return PlanJSONResponse(error_body(items or [("body", "invalid request")]), status_code=422)

    @app.exception_handler(ApiError)
    async def _api_error(_: Request, exc: ApiError) -> JSONResponse:
        return _error(exc.status, exc.field, exc.reason, headers=exc.headers)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # an undecodable body: an invalid input like any other
            return _error(422, "body", f"the request body could not be parsed: {exc.detail}")
        field = {404: "path", 405: "method", 401: "X-API-Key"}.get(exc.status_code, "request")
        return _error(exc.status_code, field, str(exc.detail), headers=getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
        return _error(500, None, "internal server error")

    # --- auth ----------------------------------------------------------------

    # Only a deployment with a key declares (and enforces) the X-API-Key scheme; the gate
    # middleware checks it before the body is read, the dependency documents it.
    require_key = key_dependency(settings.api_key) if settings.api_key else None
    auth = [Depends(require_key)] if require_key else []

    # --- middleware (last added = outermost) -----------------------------------

    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes, timeout_s=settings.body_timeout_s)
    if settings.api_key and require_key:
        app.add_middleware(
            ApiKeyGate,
            expected=settings.api_key,
            routes=lambda: protected_routes(app.routes, require_key),
        )
    if settings.cors_origin_list:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origin_list,
            allow_methods=["GET", "POST"],
            allow_headers=["Content-Type", "X-API-Key", "X-Request-ID"],
            expose_headers=["X-Request-ID", "Retry-After", "Server-Timing"],
        )
    app.add_middleware(MetricsMiddleware, registry=registry)
    app.add_middleware(RequestLog)

    # --- solving: admitted to a solver slot, off the event loop ------------------

    retry_after = {"Retry-After": str(settings.retry_after_s)}

    @contextmanager
    def seated(request: Request, kind: str) -> Iterator[Seat]:
        """The request's seat among the solver slots and queue, taken before its body is parsed;
        a 429 at once when none is free."""
        try:
            seat = pool.seat()
        except Overloaded as e:
            record(request, kind, e, None, Timing())
            raise refusal(e, 0.0, Timing()) from None
        with seat:
            yield seat

    async def solve(
        kind: str, request: Request, seat: Seat, budget_ms: float, job: Callable[[float], T]
    ) -> T:
        """``job(remaining_budget_ms)`` on a solver slot in the request's ``seat``; errors become
        answers (:func:`refusal`)."""
        arrived = getattr(request.state, "arrived", None) or time.perf_counter()
        timing = Timing()
        failure: BaseException | None = None
        try:
            return await pool.run(
                _reraise_base(job),
                seat=seat,
                arrived=arrived,
                budget_s=budget_ms / 1e3,
                backstop_s=budget_ms / 1e3 * GUARD_FACTOR + GUARD_SLACK_S,
                timing=timing,
            )
        except (Overloaded, BudgetSpentQueueing, Abandoned, DeadlineError) as e:
            failure = e
            raise refusal(e, budget_ms, timing) from None
        except Exception as e:
            failure = e
            raise
        finally:
            record(request, kind, failure, budget_ms, timing)

    async def planned(
        kind: str,
        request: Request,
        seat: Seat,
        budget_ms: float,
        job: Callable[[float], R],
        on_infeasible: Callable[[InfeasibleError], R] | None = None,
    ) -> R:
        """A planning route's answer: :func:`solve` of ``job``, timed. Bad input is a 422 and the
        solver's failure a 503; a route with ``on_infeasible`` answers "no plan" with it instead."""
        try:
            return timed(request, await solve(kind, request, seat, budget_ms, job))
        except InvalidInputError as e:
            raise invalid(e) from None
        except InfeasibleError as e:
            if on_infeasible is None:
                raise unavailable(e) from None
            return timed(request, on_infeasible(e))
        except PlanningError as e:
            raise unavailable(e) from None

    def record(
        request: Request, kind: str, failure: BaseException | None, budget_ms: float | None, timing: Timing
    ) -> None:
        """A solve's metrics, access-log fields and ``Server-Timing``, whatever its outcome."""
        arrived = getattr(request.state, "arrived", None) or time.perf_counter()
        outcome = _outcome(failure)
        registry.solve.observe(time.perf_counter() - arrived, kind, outcome)
        if outcome not in ("rejected", "queue_timeout"):
            registry.queued.observe(timing.queued_s, kind)
        log_fields = getattr(request.state, "log", None)
        if log_fields is not None:  # read by the access log (RequestLog)
            log_fields.update(
                kind=kind,
                outcome=outcome,
                budget_ms=budget_ms,
                queue_ms=round(timing.queued_s * 1e3, 3),
                solve_ms=round(timing.solved_s * 1e3, 3),
            )
        request.state.server_timing = _server_timing(timing)

    def refusal(e: Exception, budget_ms: float, timing: Timing) -> ApiError:
        if isinstance(e, Overloaded):
            return ApiError(
                429,
                None,
                f"every solver slot is busy ({pool.running()} solving, {pool.queued()} queued); retry later",
                # Closing the connection lets the retry be accepted by any worker (or replica),
                # not the busy one that holds this kept-alive connection.
                {**retry_after, "Connection": "close"},
            )
        if isinstance(e, BudgetSpentQueueing):
            return ApiError(503, "time_budget_ms", str(e), retry_after)
        if isinstance(e, Abandoned):
            return ApiError(503, "time_budget_ms", "the planner did not answer within its time budget")
        assert isinstance(e, DeadlineError)
        if timing.had_to_queue and timing.queued_s > QUEUED_SHARE_FOR_503 * budget_ms / 1e3:
            return ApiError(
                503,
                "time_budget_ms",
                f"{e.reason} (after {timing.queued_s * 1e3:.0f} ms queued)",
                retry_after,
            )
        return ApiError(
            422, "time_budget_ms", f"{e.reason}: {budget_ms:g} ms is too small to plan this request"
        )

    def invalid(e: InvalidInputError) -> ApiError:
        return ApiError(422, core_field(e.field), e.reason)

    def unavailable(e: PlanningError) -> ApiError:
        return ApiError(503, None, f"the solver could not decide: {e.reason}")

    def over_cap(n: int) -> None:
        if n > settings.max_obstacles:
            raise ApiError(
                422,
                "static_obstacles",
                f"{n} obstacles in total; at most {settings.max_obstacles} are accepted",
            )

    def capped_steps(req: schemas.MissionRequest) -> dict[str, int]:
        """``max_steps`` within ``max_mission_windows`` (bounded answers), or a 422 naming it."""
        cap = settings.max_mission_windows
        if req.max_steps is not None and req.max_steps > cap:
            raise ApiError(422, "max_steps", f"{req.max_steps} windows requested; at most {cap} are served")
        distance = math.dist(req.start, req.goal)
        fewest = math.ceil(distance / req.limits.max_length)
        if fewest > cap:
            raise ApiError(
                422,
                "max_steps",
                f"start to goal takes at least {fewest} windows (segments of at most "
                f"{req.limits.max_length:g} m); at most {cap} are served",
            )
        if req.max_steps is not None:
            return {"max_steps": req.max_steps}
        # The core's own budget when none is sent (Mission::step_budget in the core's mission
        # module): kept unless it exceeds the cap.
        core_default = math.ceil(4.0 * distance / req.limits.min_length) + 40
        return {"max_steps": cap} if core_default > cap else {}

    def answer_doc(
        result: uavplan.WindowResult | uavplan.MissionResult, samples_hz: float | None, local: Any = None
    ) -> dict[str, Any]:
        """The answer document of a result; with the ``LocalScenario`` of a geographic request,
        in both frames."""
        doc = result.to_dict()
        if samples_hz is not None:
            doc["samples"] = samples(result, samples_hz)
        if local is not None:
            doc = dict(local.answer(doc))
        return doc

    def answer(
        result: uavplan.WindowResult | uavplan.MissionResult, samples_hz: float | None, local: Any = None
    ) -> JSONResponse:
        """The JSON answer of a result, rendered where it is called (on the solver thread)."""
        return PlanJSONResponse(answer_doc(result, samples_hz, local))

    def infeasible_window(reason: str, samples_hz: float | None) -> dict[str, Any]:
        """The 200 answer of a window that no start could plan: nothing to fly, and why."""
        return {
            "status": "infeasible",
            "reason": reason,
            "segments": [],
            "tail": [],
            "backup": [],
            "backup_follows": 0,
            "backup_lap": 0,
            "resume_rescue_after": 0,
            "commit": 0,
            "reached_goal": False,
            "objective_value": None,
            "min_clearance": None,
            "stats": None,
            "samples": [] if samples_hz is not None else None,
        }

    def samples(result: uavplan.WindowResult | uavplan.MissionResult, rate_hz: float) -> list[dict[str, Any]]:
        """``samples`` of an answer: its committed and planned segments at ``rate_hz``, capped."""
        try:
            rows = result.sample(rate_hz, max_samples=schemas.MAX_SAMPLES)
        except InvalidInputError as e:
            raise invalid(e) from None
        return [
            {"t": r[0], "position": [r[1], r[2]], "velocity": [r[3], r[4]], "heading": r[5]}
            for r in rows.tolist()
        ]

    def in_both_frames(result: dict[str, Any], req: schemas.Geographic) -> dict[str, Any]:
        """A fleet answer, with its ``geo`` block when the request was geographic."""
        local = req.geographic()
        return result if local is None else dict(local.answer(result))

    def check_format(req: schemas.MissionRequest) -> None:
        """A file answer needs the Earth: an origin, and for F3548 a start time (else a 422)."""
        local = req.geographic()
        if req.format is None:
            return
        if local is None:
            raise ApiError(422, "format", f"{req.format} needs a geographic document: name an origin")
        if req.format == "f3548" and local.start_time is None:
            raise ApiError(422, "start_time", "f3548 volumes need absolute times: name a start_time")

    def exported(result: uavplan.MissionResult, req: schemas.MissionRequest, doc: dict[str, Any]) -> Response:
        """The planned mission as the requested airspace file, in WGS84 from the document's origin."""
        local = req.geographic()
        assert req.format is not None and local is not None
        try:
            text = uavplan.export(
                result,
                req.format,
                origin=local.frame,
                start_time=local.start_time,
                static_obstacles=doc.get("static_obstacles", []),
                no_fly_zones=doc.get("no_fly_zones", []),
                altitude=50.0 if local.altitude is None else local.altitude,
            )
        except uavplan.GeoInputError as e:
            raise ApiError(422, e.field, e.reason) from None
        return Response(text, media_type=schemas.EXPORT_MEDIA_TYPES[req.format])

    def timed(request: Request, response: R) -> R:
        response.headers["Server-Timing"] = request.state.server_timing
        return response

    err: dict[str, Any] = {"model": schemas.ErrorResponse}
    common: dict[int | str, dict[str, Any]] = {401: err, 408: err, 413: err, 422: err, 429: err, 503: err}

    def window_count(req: schemas.PlanRequest) -> int:
        """Obstacles and zones of a window, counted against ``max_obstacles``."""
        return (
            len(req.static_obstacles)
            + len(req.dynamic_obstacles)
            + len(req.trajectory_obstacles)
            + len(req.no_fly_zones)
        )

    # --- routes ----------------------------------------------------------------

    @app.post(
        "/plan",
        response_model=None,
        responses={200: {"model": schemas.PlanResponse}, **common},
        dependencies=auth,
        summary="Plan one receding-horizon window",
        openapi_extra=documented(schemas.PlanRequest, schemas.plan_examples()),
    )
    async def plan(request: Request) -> JSONResponse:
        with seated(request, "window") as seat:
            req = await parsed(request, schemas.PlanRequest)
            over_cap(window_count(req))
            kwargs = req.planner_kwargs()
            budget = settings.plan_budget(req.time_budget_ms)

            def job(ms: float) -> JSONResponse:
                result = uavplan.plan_window(**kwargs, time_budget_ms=ms, planner=planner)
                return answer(result, req.samples_hz, req.geographic())

            def no_plan(e: InfeasibleError) -> JSONResponse:
                return PlanJSONResponse(infeasible_window(e.reason, req.samples_hz))

            return await planned("window", request, seat, budget, job, no_plan)

    # --- batches of windows ------------------------------------------------------

    def batch_entry(index: int, raw: Any) -> schemas.PlanRequest | dict[str, Any]:
        """Window ``index`` of a batch, validated on its own, or its error entry."""
        try:
            req = schemas.PlanRequest.model_validate(raw)
            over_cap(window_count(req))
            return req
        except ValidationError as e:
            items: list[tuple[str | None, str]] = [
                (_loc(tuple(err.get("loc", ()))), _reason(dict(err))) for err in e.errors()
            ]
            return batch_error(index, 422, items or [("body", "invalid window")])
        except ApiError as e:
            return batch_error(index, e.status, [(e.field, e.reason)])

    def batch_error(index: int, status: int, items: list[tuple[str | None, str]]) -> dict[str, Any]:
        """A batch entry that got no answer, its fields prefixed with its place in the batch."""
        prefix = f"windows.{index}"
        named: list[tuple[str | None, str]] = [
            (prefix if f in (None, "body") else f"{prefix}.{f}", reason) for f, reason in items
        ]
        return {"status": "error", "status_code": status, **error_body(named)}

    def batch_job(
        index: int, req: schemas.PlanRequest, budget_ms: float
    ) -> Callable[[float], dict[str, Any]]:
        """Window ``index`` of a batch as a solver-thread job: its ``POST /plan`` answer document,
        or the error entry of what ``POST /plan`` would have refused."""
        kwargs = req.planner_kwargs()

        def job(ms: float) -> dict[str, Any]:
            try:
                result = uavplan.plan_window(**kwargs, time_budget_ms=ms, planner=planner)
            except InfeasibleError as e:
                return infeasible_window(e.reason, req.samples_hz)
            except InvalidInputError as e:
                return batch_error(index, 422, [(core_field(e.field), e.reason)])
            except DeadlineError as e:
                too_small = f"{e.reason}: {budget_ms:g} ms is too small to plan this request"
                return batch_error(index, 422, [("time_budget_ms", too_small)])
            except PlanningError as e:
                return batch_error(index, 503, [(None, f"the solver could not decide: {e.reason}")])
            return answer_doc(result, req.samples_hz, req.geographic())

        return _reraise_base(job)

    def batch_failure(index: int, e: Exception) -> dict[str, Any]:
        """The error entry of a batch window whose job did not answer: its budget went waiting
        for a solver thread, it outlived the backstop, or a bug."""
        if isinstance(e, BudgetSpentQueueing):
            return batch_error(index, 503, [("time_budget_ms", str(e))])
        if isinstance(e, Abandoned):
            return batch_error(
                index, 503, [("time_budget_ms", "the planner did not answer within its time budget")]
            )
        log.error("unhandled error in batch window %d", index, exc_info=e)
        return batch_error(index, 500, [(None, "internal server error")])

    def batch_result(
        index: int,
        entry: schemas.PlanRequest | dict[str, Any],
        planned: dict[str, Any] | Exception | None,
    ) -> dict[str, Any]:
        """Entry ``index`` of a batch's answer: its error when it was refused before planning,
        else its plan or the error its planning ended with."""
        if isinstance(entry, dict):
            return entry
        if isinstance(planned, Exception):
            return batch_failure(index, planned)
        assert planned is not None
        return planned

    @app.post(
        "/plan/batch",
        response_model=None,
        responses={200: {"model": schemas.PlanBatchResponse}, **common},
        dependencies=auth,
        summary="Plan a batch of independent windows across the solver threads",
        openapi_extra=documented(schemas.PlanBatchRequest),
    )
    async def plan_batch(request: Request) -> Response:
        """Each window is what ``POST /plan`` takes and answers, in the same order; its budget
        counts from the batch's arrival. One bad window gets its own error entry."""
        with seated(request, "batch") as seat:
            arrived = getattr(request.state, "arrived", None) or time.perf_counter()
            req = await parsed(request, schemas.PlanBatchRequest)
            entries: list[schemas.PlanRequest | dict[str, Any]] = await anyio.to_thread.run_sync(
                lambda: [batch_entry(i, raw) for i, raw in enumerate(req.windows)]
            )
            valid = [(i, e) for i, e in enumerate(entries) if isinstance(e, schemas.PlanRequest)]
            budgets = {i: settings.plan_budget(e.time_budget_ms) for i, e in valid}
            timing = Timing()
            planned = await pool.run_batch(
                [(batch_job(i, e, budgets[i]), budgets[i] / 1e3) for i, e in valid],
                seat=seat,
                arrived=arrived,
                backstop_s=max(budgets.values(), default=0.0) / 1e3 * GUARD_FACTOR + GUARD_SLACK_S,
                timing=timing,
            )
            # Each window's own outcome is in its entry; the batch itself was answered.
            registry.solve.observe(time.perf_counter() - arrived, "batch", "ok")
            log_fields = getattr(request.state, "log", None)
            if log_fields is not None:
                log_fields.update(kind="batch", outcome="ok", windows=len(entries))
            answers = dict(zip((i for i, _ in valid), planned, strict=True))
            results = [batch_result(i, entry, answers.get(i)) for i, entry in enumerate(entries)]
            body = await anyio.to_thread.run_sync(render_json, {"results": results})
            response = Response(body, media_type="application/json")
            response.headers["Server-Timing"] = _server_timing(timing)
            return response

    @app.post(
        "/missions",
        response_model=None,
        responses={200: {"model": schemas.MissionResponse}, **common},
        dependencies=auth,
        summary="Plan a whole mission (receding horizon or full knowledge)",
        openapi_extra=documented(schemas.MissionRequest, schemas.mission_examples()),
    )
    async def missions(request: Request) -> Response:
        with seated(request, "mission") as seat:
            req = await parsed(request, schemas.MissionRequest)
            over_cap(req.obstacle_count())
            doc = {**req.scenario_doc(), **capped_steps(req)}
            fn = uavplan.plan_full_knowledge if req.mode == "full_knowledge" else uavplan.plan_mission
            budget = settings.mission_budget(req.time_budget_ms)
            check_format(req)

            def job(ms: float) -> Response:
                result = fn(doc, time_budget_ms=ms, planner=planner)
                if req.format is not None:
                    return exported(result, req, doc)
                return answer(result, req.samples_hz, req.geographic())

            def no_safe_plan(e: InfeasibleError) -> JSONResponse:
                return PlanJSONResponse(
                    {
                        "status": "no_safe_plan",
                        "reached_goal": False,
                        "reason": e.reason,
                        "mode": req.mode,
                        "objective": req.objective,
                        "segments": [],
                        "backup": [],
                        "backup_lap": 0,
                        "windows": [],
                        "metrics": None,
                        "samples": [] if req.samples_hz is not None else None,
                    }
                )

            return await planned("mission", request, seat, budget, job, no_safe_plan)

    def fleet_steps(req: schemas.FleetMissionRequest) -> dict[str, int]:
        """A fleet mission's ``max_steps`` within ``max_mission_windows``, or a 422 naming it."""
        cap = settings.max_mission_windows
        if req.max_steps is not None and req.max_steps > cap:
            raise ApiError(422, "max_steps", f"{req.max_steps} steps requested; at most {cap} are served")
        return {"max_steps": req.max_steps or cap}

    @app.post(
        "/fleet/plan",
        response_model=None,
        responses={200: {"model": schemas.FleetPlanResponse}, **common},
        dependencies=auth,
        summary="Plan one window for every aircraft of a fleet, deconflicted",
        openapi_extra=documented(schemas.FleetPlanRequest),
    )
    async def fleet_plan(request: Request) -> JSONResponse:
        with seated(request, "fleet_window") as seat:
            req = await parsed(request, schemas.FleetPlanRequest)
            over_cap(req.obstacle_count())
            doc = req.core_doc()
            budget = settings.plan_budget(req.time_budget_ms)

            def job(ms: float) -> JSONResponse:
                result = uavplan.plan_fleet_window({**doc, "time_budget_ms": ms}, planner=planner)
                return PlanJSONResponse(in_both_frames(result, req))

            return await planned("fleet_window", request, seat, budget, job)

    @app.post(
        "/fleet/missions",
        response_model=None,
        responses={200: {"model": schemas.FleetMissionResponse}, **common},
        dependencies=auth,
        summary="Fly a fleet mission: one deconflicted fleet window per step",
        openapi_extra=documented(schemas.FleetMissionRequest),
    )
    async def fleet_missions(request: Request) -> JSONResponse:
        with seated(request, "fleet_mission") as seat:
            req = await parsed(request, schemas.FleetMissionRequest)
            over_cap(req.obstacle_count())
            doc = {**req.core_doc(), **fleet_steps(req)}
            budget = settings.mission_budget(req.time_budget_ms)

            def job(ms: float) -> JSONResponse:
                result = uavplan.plan_fleet_mission(doc, time_budget_ms=ms, planner=planner)
                return PlanJSONResponse(in_both_frames(result, req))

            return await planned("fleet_mission", request, seat, budget, job)

    # Public, like the viewer page that loads it before any key is typed: it plans nothing.
    # A plain function, so FastAPI runs it in a worker thread (a dense field takes milliseconds).
    @app.get(
        "/scenarios/{kind}",
        response_model=None,
        responses={200: {"model": schemas.Scenario}, 422: err},
        summary="A generated scenario: a random field by seed, or the paper's Figure 9 or 10",
    )
    def scenario(
        kind: schemas.ScenarioKind,
        seed: Annotated[int, Query(ge=0, le=schemas.MAX_SEED, description="draws paper and dense")] = 1,
        objective: schemas.Objective = schemas.DEFAULTS["objective"],
        variant: Annotated[
            schemas.FigureVariant, Query(description="figure velocities: as printed or as coded")
        ] = "paper",
    ) -> JSONResponse:
        try:
            return PlanJSONResponse(scenarios.generate(kind, seed, objective, variant))
        except InvalidInputError as e:
            raise invalid(e) from None

    @app.get("/healthz", summary="Liveness")
    async def healthz() -> dict[str, str]:
        return {"status": "ok"}

    self_check: dict[str, str] = {}

    def tiny_plan() -> str:
        doc = {
            "state": {"position": [0.0, 0.0]},
            "goal": [30.0, 0.0],
            "segments": 1,
            "time_budget_ms": 2000.0,
        }
        return planner.plan_window(doc).status

    @app.get(
        "/readyz",
        responses={503: err},
        summary="Readiness: the planner answered its self-check; never waits for a solver slot",
    )
    async def readyz() -> dict[str, Any]:
        if "planner" not in self_check:
            try:  # once per process, on the shared thread pool, not on a solver slot
                self_check["planner"] = await anyio.to_thread.run_sync(
                    _reraise_base(lambda _: tiny_plan()), 0.0
                )
            except (PlanningError, InvalidInputError, RuntimeError) as e:
                raise ApiError(503, None, f"the planner did not answer a tiny plan: {e}") from None
        return {
            "status": "ready",
            "planner": self_check["planner"],
            "core_version": app.version,
            "solver_slots": pool.slots,
            "solving": pool.running(),
            "queued": pool.queued(),
        }

    @app.get(
        "/metrics",
        response_model=None,
        dependencies=auth,
        responses={
            200: {
                "description": "Prometheus text format",
                "content": {"text/plain": {"schema": {"type": "string"}}},
            },
            401: err,
        },
        summary="Prometheus metrics (this worker process)",
    )
    async def metrics() -> PlainTextResponse:
        return PlainTextResponse(registry.render(), media_type=CONTENT_TYPE)

    # The planning routes read their bodies off the event loop (uavplan.service.bodies).
    register_schemas(
        app,
        [
            schemas.PlanRequest,
            schemas.PlanBatchRequest,
            schemas.MissionRequest,
            schemas.FleetPlanRequest,
            schemas.FleetMissionRequest,
        ],
    )
    mount_viewer(app)
    return app


app = create_app()
