"""The service's one error shape, ``{"detail": [{"field": ..., "reason": ...}]}``, and the
exception that carries it out of a route."""

from __future__ import annotations

from typing import Any

from fastapi.responses import JSONResponse


class ApiError(Exception):
    """An error answer: HTTP status, the field at fault (or None), why, and any headers
    (``Retry-After`` on 429 and 503)."""

    def __init__(
        self, status: int, field: str | None, reason: str, headers: dict[str, str] | None = None
    ) -> None:
        super().__init__(reason)
        self.status, self.field, self.reason, self.headers = status, field, reason, headers


def error_body(items: list[tuple[str | None, str]]) -> dict[str, Any]:
    return {"detail": [{"field": f, "reason": r} for f, r in items]}


def error_response(
    status: int, field: str | None, reason: str, headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse(error_body([(field, reason)]), status_code=status, headers=headers)
