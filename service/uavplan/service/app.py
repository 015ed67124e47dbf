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
  is nothing to continue on) → 503 with the reason.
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
  key), 404/405, 413 (body too large), 422 (validation, including a start or
  goal inside an obstacle: ``{"field": "state.position", "reason": "lies
  inside static_obstacles[3]"}``), 503 (time budget), 500 (a bug; no trace).
"""

from __future__ import annotations

import logging
import math
import re
import secrets
import time
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import anyio
import anyio.to_thread
from fastapi import Body, Depends, FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, PlainTextResponse
from fastapi.security import APIKeyHeader
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import uavplan
from uavplan import DeadlineError, InfeasibleError, InvalidInputError, PlanningError, scenarios
from uavplan.service import schemas
from uavplan.service.metrics import CONTENT_TYPE, MetricsMiddleware, Registry
from uavplan.service.settings import Settings
from uavplan.service.viewer import mount_viewer

log = logging.getLogger("uavplan.service")

T = TypeVar("T")

#: Slack added to a time budget before a request is abandoned (the core
#: normally returns within its budget; this is the never-hang backstop).
GUARD_FACTOR = 2.0
GUARD_SLACK_S = 5.0
#: What is left of a budget that queueing used up entirely, ms.
MIN_BUDGET_MS = 0.001

key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="required if UAVPLAN_API_KEY is set"
)


class ApiError(Exception):
    """An error answer: HTTP status, the field at fault (or None) and why."""

    def __init__(self, status: int, field: str | None, reason: str) -> None:
        super().__init__(reason)
        self.status, self.field, self.reason = status, field, reason


def error_body(items: list[tuple[str | None, str]]) -> dict[str, Any]:
    return {"detail": [{"field": f, "reason": r} for f, r in items]}


def _error(
    status: int, field: str | None, reason: str, headers: dict[str, str] | None = None
) -> JSONResponse:
    return PlanJSONResponse(error_body([(field, reason)]), status_code=status, headers=headers)


def _finite_json(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN or infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_json(v) for v in value]
    return value


class PlanJSONResponse(JSONResponse):
    """JSON that never fails on a stray NaN or infinity: such a number becomes null."""

    def render(self, content: Any) -> bytes:
        try:
            return super().render(content)
        except ValueError:
            return super().render(_finite_json(content))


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
    """Rejects request bodies over ``max_bytes`` with 413, whether or not Content-Length is sent."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def _reject(self, scope: Scope, send: Send) -> None:
        body = error_body([("body", f"request body exceeds {self.max_bytes} bytes")])
        await JSONResponse(body, status_code=413)(scope, _no_receive, send)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes:
                    await self._reject(scope, send)
                    return
        chunks: list[bytes] = []
        total = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return  # client went away
            chunk = message.get("body", b"")
            total += len(chunk)
            if total > self.max_bytes:
                await self._reject(scope, send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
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


def _reraise_base(fn: Callable[[], T]) -> Callable[[], T]:
    """A Rust panic surfaces as a BaseException; make it an ordinary one (→ 500)."""

    def run() -> T:
        try:
            return fn()
        except Exception:
            raise
        except (KeyboardInterrupt, SystemExit, GeneratorExit):
            raise
        except BaseException as e:  # noqa: B036 - pyo3 PanicException
            raise RuntimeError(f"planner panic: {e}") from None

    return run


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new service application with its own settings and metrics."""
    settings = settings or Settings()
    # This application's planner handle: its guide cache lives and dies with the app.
    planner = uavplan.Planner()
    registry = Registry()
    limiter: dict[str, anyio.CapacityLimiter] = {}

    app = FastAPI(
        title="uavplan",
        version=getattr(uavplan._core, "__version__", "0"),
        summary="Receding-horizon UAV path planning on quadratic Bézier segments",
        description=__doc__,
    )
    app.state.settings = settings
    app.state.metrics = registry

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
        return _error(exc.status, exc.field, exc.reason)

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

    # --- middleware (last added = outermost) -----------------------------------

    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    if settings.cors_origin_list:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origin_list,
            allow_methods=["GET", "POST"],
            allow_headers=["Content-Type", "X-API-Key"],
        )
    app.add_middleware(MetricsMiddleware, registry=registry)

    # --- auth ----------------------------------------------------------------

    async def require_key(key: Annotated[str | None, Depends(key_header)]) -> None:
        expected = settings.api_key
        if expected and not (key and secrets.compare_digest(key.encode(), expected.encode())):
            raise ApiError(401, "X-API-Key", "missing or invalid API key")

    # Only a deployment with a key declares (and enforces) the X-API-Key scheme.
    auth = [Depends(require_key)] if settings.api_key else []

    # --- solving off the event loop --------------------------------------------

    async def solve(kind: str, budget_ms: float, call: Callable[[float], T]) -> T:
        """Run ``call(remaining_budget_ms)`` in a worker thread, never longer than the guard."""
        if "l" not in limiter:
            limiter["l"] = anyio.CapacityLimiter(settings.solver_threads)
        arrived = time.perf_counter()

        def run() -> T:
            # The budget counts from the request's arrival, so time spent waiting
            # for a solver thread is spent; once it is all gone the core still
            # gets a token budget and gives its own deadline answer.
            waited_ms = (time.perf_counter() - arrived) * 1e3
            return call(max(budget_ms - waited_ms, MIN_BUDGET_MS))

        outcome = "error"
        try:
            with anyio.fail_after(budget_ms / 1e3 * GUARD_FACTOR + GUARD_SLACK_S):
                result = await anyio.to_thread.run_sync(
                    _reraise_base(run), abandon_on_cancel=True, limiter=limiter["l"]
                )
            outcome = "ok"
            return result
        except TimeoutError:
            outcome = "abandoned"
            raise ApiError(
                503, "time_budget_ms", "the planner did not answer within its time budget"
            ) from None
        except InvalidInputError:
            outcome = "invalid"
            raise
        except InfeasibleError:
            outcome = "infeasible"
            raise
        except DeadlineError:
            outcome = "deadline"
            raise
        except PlanningError:
            outcome = "solver_error"
            raise
        finally:
            registry.solve.observe(time.perf_counter() - arrived, kind, outcome)

    def invalid(e: InvalidInputError) -> ApiError:
        return ApiError(422, core_field(e.field), e.reason)

    def unavailable(e: PlanningError) -> ApiError:
        if isinstance(e, DeadlineError):
            return ApiError(503, "time_budget_ms", e.reason)
        return ApiError(503, None, f"the solver could not decide: {e.reason}")

    def over_cap(n: int) -> None:
        if n > settings.max_obstacles:
            raise ApiError(
                422,
                "static_obstacles",
                f"{n} obstacles in total; at most {settings.max_obstacles} are accepted",
            )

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

    err: dict[str, Any] = {"model": schemas.ErrorResponse}
    common: dict[int | str, dict[str, Any]] = {401: err, 413: err, 422: err, 503: err}

    # --- routes ----------------------------------------------------------------

    @app.post(
        "/plan",
        response_model=None,
        responses={200: {"model": schemas.PlanResponse}, **common},
        dependencies=auth,
        summary="Plan one receding-horizon window",
    )
    async def plan(
        req: Annotated[schemas.PlanRequest, Body(openapi_examples=schemas.plan_examples())],
    ) -> JSONResponse:
        over_cap(len(req.static_obstacles) + len(req.dynamic_obstacles))
        kwargs = req.planner_kwargs()
        budget = settings.plan_budget(req.time_budget_ms)
        try:
            result = await solve(
                "window", budget, lambda ms: uavplan.plan_window(**kwargs, time_budget_ms=ms, planner=planner)
            )
        except InvalidInputError as e:
            raise invalid(e) from None
        except InfeasibleError as e:
            return PlanJSONResponse(
                {
                    "status": "infeasible",
                    "reason": e.reason,
                    "segments": [],
                    "tail": [],
                    "backup": [],
                    "backup_follows": 0,
                    "backup_lap": 0,
                    "commit": 0,
                    "reached_goal": False,
                    "objective_value": None,
                    "min_clearance": None,
                    "stats": None,
                    "samples": [] if req.samples_hz is not None else None,
                }
            )
        except PlanningError as e:
            raise unavailable(e) from None
        doc = result.to_dict()
        if req.samples_hz is not None:
            doc["samples"] = samples(result, req.samples_hz)
        return PlanJSONResponse(doc)

    @app.post(
        "/missions",
        response_model=None,
        responses={200: {"model": schemas.MissionResponse}, **common},
        dependencies=auth,
        summary="Plan a whole mission (receding horizon or full knowledge)",
    )
    async def missions(
        req: Annotated[schemas.MissionRequest, Body(openapi_examples=schemas.mission_examples())],
    ) -> JSONResponse:
        over_cap(req.obstacle_count())
        doc = req.scenario_doc()
        fn = uavplan.plan_full_knowledge if req.mode == "full_knowledge" else uavplan.plan_mission
        budget = settings.mission_budget(req.time_budget_ms)
        try:
            result = await solve("mission", budget, lambda ms: fn(doc, time_budget_ms=ms, planner=planner))
        except InvalidInputError as e:
            raise invalid(e) from None
        except InfeasibleError as e:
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
        except PlanningError as e:
            raise unavailable(e) from None
        doc = result.to_dict()
        if req.samples_hz is not None:
            doc["samples"] = samples(result, req.samples_hz)
        return PlanJSONResponse(doc)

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

    @app.get("/readyz", responses={503: err}, summary="Readiness: the planner answers a tiny plan")
    async def readyz() -> dict[str, Any]:
        def tiny(ms: float) -> uavplan.WindowResult:
            return uavplan.plan_window({"position": [0.0, 0.0]}, [30.0, 0.0], segments=1, time_budget_ms=ms)

        try:
            result = await solve("readyz", 2000.0, tiny)
        except (PlanningError, InvalidInputError) as e:
            raise ApiError(503, None, f"the planner did not answer a tiny plan: {e}") from None
        return {"status": "ready", "planner": result.status, "core_version": app.version}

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

    mount_viewer(app)
    return app


app = create_app()
