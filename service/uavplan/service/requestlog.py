"""Request ids and the access log: one JSON line per request.

The id is the client's ``X-Request-ID`` when it is a sane token (at most 128 characters of
letters, digits and ``-._:``), else a new one; it is echoed in the answer. The line says the
method, path, matched route, status, duration, and what the routes record in
``request.state.log`` (the planner's outcome, queue and solve time).
"""

from __future__ import annotations

import json
import logging
import re
import sys
import time
import uuid
from typing import Any

from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from uavplan.service.metrics import method_label, route_label

HEADER = "X-Request-ID"
_SANE_ID = re.compile(r"[A-Za-z0-9\-._:]{1,128}")
#: Longest path written to the log (the client's, so bounded).
MAX_LOGGED_PATH = 200

log = logging.getLogger("uavplan.access")


def ensure_handler() -> None:
    """Give the access logger its own plain stderr handler (the line is already JSON) unless the
    host application configured one."""
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False


def request_id(scope: Scope) -> str:
    given = next((v for k, v in scope.get("headers", []) if k == b"x-request-id"), b"")
    text = given.decode("latin-1")
    return text if _SANE_ID.fullmatch(text) else uuid.uuid4().hex


class RequestLog:
    """Outermost middleware: the request's id, its arrival time (``scope["state"]["arrived"]``,
    from which budgets count) and its access-log line."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        arrived = time.perf_counter()
        rid = request_id(scope)
        state = scope.setdefault("state", {})
        state.update(arrived=arrived, request_id=rid, log={})
        status = {"code": 500}

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
                message.setdefault("headers", [])
                MutableHeaders(scope=message)[HEADER] = rid
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            log.info(json.dumps(self.line(scope, rid, status["code"], arrived), separators=(",", ":")))

    @staticmethod
    def line(scope: Scope, rid: str, status: int, arrived: float) -> dict[str, Any]:
        client = scope.get("client")
        return {
            "ts": round(time.time(), 3),
            "request_id": rid,
            "method": method_label(scope.get("method", "")),
            "path": scope.get("path", "")[:MAX_LOGGED_PATH],
            "route": route_label(scope),
            "status": status,
            "duration_ms": round((time.perf_counter() - arrived) * 1e3, 3),
            "client": client[0] if client else None,
            **scope["state"].get("log", {}),
        }
