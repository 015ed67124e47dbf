"""The API key: checked at the edge, before a body is read or parsed, on the routes that
declare it (``Depends(require_key)``), so that a client without the key learns nothing from
the parser and costs no body read."""

from __future__ import annotations

import secrets
from collections.abc import Callable, Iterable
from typing import Annotated

from fastapi import Depends
from fastapi.routing import APIRoute
from fastapi.security import APIKeyHeader
from starlette.routing import BaseRoute
from starlette.types import ASGIApp, Receive, Scope, Send

from uavplan.service.errors import ApiError, error_response

HEADER = "X-API-Key"

key_header = APIKeyHeader(name=HEADER, auto_error=False, description="required if UAVPLAN_API_KEY is set")


def key_matches(given: str | bytes | None, expected: str) -> bool:
    """Constant-time comparison (no timing oracle on the key)."""
    if given is None:
        return False
    raw = given if isinstance(given, bytes) else given.encode()
    return secrets.compare_digest(raw, expected.encode())


def key_dependency(expected: str) -> Callable[[str | None], None]:
    """The route dependency: it declares the scheme in OpenAPI and checks the key again."""

    def require_key(key: Annotated[str | None, Depends(key_header)]) -> None:
        if not key_matches(key, expected):
            raise ApiError(401, HEADER, "missing or invalid API key")

    return require_key


def protected_routes(routes: Iterable[BaseRoute], dependency: object) -> dict[str, BaseRoute]:
    """Path → route of every API route that depends on ``dependency`` (paths without parameters)."""
    return {
        r.path: r
        for r in routes
        if isinstance(r, APIRoute) and any(d.dependency is dependency for d in r.dependencies)
    }


class ApiKeyGate:
    """Answers 401 before the body is read when a protected route is called without the key.

    ``routes`` gives the protected routes once the application has them all (read on the first
    request). The route is recorded in the scope, so a 401 is counted under its route."""

    def __init__(self, app: ASGIApp, expected: str, routes: Callable[[], dict[str, BaseRoute]]) -> None:
        self.app, self.expected, self._routes = app, expected, routes
        self._protected: dict[str, BaseRoute] | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            if self._protected is None:
                self._protected = self._routes()
            route = self._protected.get(scope["path"])
            if route is not None and not key_matches(_header(scope, b"x-api-key"), self.expected):
                scope["route"] = route
                await error_response(401, HEADER, "missing or invalid API key")(scope, receive, send)
                return
        await self.app(scope, receive, send)


def _header(scope: Scope, name: bytes) -> bytes | None:
    return next((v for k, v in scope.get("headers", []) if k == name), None)
