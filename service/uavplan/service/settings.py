"""Service settings from environment variables (prefix ``UAVPLAN_``).

This class is the one source of truth: each field's description is its documentation, and the
table in ``docs/guide.md`` ("Service settings") is rendered from it by
``python -m uavplan.service.settings docs/guide.md`` (``tests/test_settings_docs.py`` fails when
they differ). ``uavplan serve`` and the container read the server's own settings (timeouts,
connection cap) from here too.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

MIB = 1024 * 1024


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="UAVPLAN_", extra="ignore")

    api_key: str | None = Field(
        default=None,
        description="if set, `X-API-Key` must match (401 otherwise, before the body is read); "
        "`/healthz`, `/readyz`, `/docs`, the viewer and `/scenarios` stay open",
    )
    max_obstacles: int = Field(default=5000, ge=0, description="static + dynamic obstacles per request")
    max_body_bytes: int = Field(default=2_000_000, ge=1, description="larger request bodies get 413")
    default_time_budget_ms: float = Field(
        default=1000.0, gt=0, description="`POST /plan` budget when none is given"
    )
    max_time_budget_ms: float = Field(default=10_000.0, gt=0, description="cap on a requested `/plan` budget")
    default_mission_budget_ms: float = Field(
        default=20_000.0, gt=0, description="`POST /missions` budget when none is given"
    )
    max_mission_budget_ms: float = Field(
        default=60_000.0, gt=0, description="cap on a requested mission budget"
    )
    max_mission_windows: int = Field(
        default=5000,
        ge=1,
        description="most windows (so committed segments and `windows` entries) a `POST /missions` answer "
        "holds: a larger `max_steps`, or a mission whose straight line alone needs more, is a 422 naming "
        "`max_steps`; a mission without `max_steps` stops at it (`step_budget_exhausted`)",
    )
    solver_threads: int = Field(
        default_factory=lambda: os.cpu_count() or 1,
        ge=1,
        description="solves at once per worker process (its solver slots)",
        json_schema_extra={"shown_default": "CPU count"},  # computed at start-up,
    )
    solver_queue: int = Field(
        default=2,
        ge=0,
        description="requests that may wait for a solver slot; beyond them 429 with `Retry-After` at once",
    )
    retry_after_s: int = Field(default=1, ge=1, description="`Retry-After` of a 429 or a queue's 503, s")
    guide_cache_max_bytes: int = Field(
        default=128 * MIB,
        ge=0,
        description="memory the cache of shortest-path guides may hold per worker process, bytes "
        "(a guide's size grows with the square of its circles); 0 keeps none",
    )
    cors_origins: str = Field(default="", description="comma-separated allowed origins, or `*`; empty is off")
    host: str = Field(default="127.0.0.1", description="bind address of `uavplan serve`")
    port: int = Field(default=8000, ge=0, le=65535, description="port of `uavplan serve`")
    workers: int = Field(default=1, ge=1, description="uvicorn worker processes")
    log_level: str = Field(default="info", description="uvicorn's log level")
    forwarded_allow_ips: str = Field(
        default="127.0.0.1",
        description="whose `X-Forwarded-*` headers uvicorn trusts (`*` behind a cluster LB)",
    )
    limit_concurrency: int = Field(
        default=256,
        ge=1,
        description="connections and requests a worker serves at once; beyond it uvicorn answers 503 "
        "(connections still sending their head count too, until `UAVPLAN_HEADER_TIMEOUT_S` drops them; "
        "bodies in flight take at most this many times `UAVPLAN_MAX_BODY_BYTES`)",
    )
    timeout_keep_alive_s: int = Field(
        default=5, ge=1, description="an idle keep-alive connection is closed after this, s"
    )
    header_timeout_s: float = Field(
        default=10.0,
        gt=0,
        description="a request's head (request line and headers) not complete within this of the "
        "connection opening, or of its first byte on a kept-alive connection, is answered 408 and the "
        "connection closed, s",
    )
    body_timeout_s: float = Field(
        default=10.0,
        gt=0,
        description="a request body not complete within this is answered 408 and dropped, s",
    )
    timeout_graceful_shutdown_s: int = Field(
        default=20,
        ge=1,
        description="on SIGTERM, requests still running after this are cut, s (keep it under the "
        "orchestrator's grace period)",
    )

    @property
    def cors_origin_list(self) -> list[str]:
        return [o.strip() for o in self.cors_origins.split(",") if o.strip()]

    def plan_budget(self, requested: float | None) -> float:
        """The time budget of a ``/plan`` request, ms: the default, or the request's capped."""
        return min(
            requested if requested is not None else self.default_time_budget_ms, self.max_time_budget_ms
        )

    def mission_budget(self, requested: float | None) -> float:
        return min(
            requested if requested is not None else self.default_mission_budget_ms, self.max_mission_budget_ms
        )


# --- the documentation table ------------------------------------------------------------

START, END = "<!-- settings:start -->", "<!-- settings:end -->"


def table() -> str:
    """The settings as a Markdown table: variable, default, meaning."""
    rows = ["| Variable | Default | Meaning |", "| --- | --- | --- |"]
    for name, info in Settings.model_fields.items():
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        default = extra.get("shown_default") or ("unset" if info.default is None else repr(info.default))
        shown = str(default).strip("'") or "empty"
        rows.append(f"| `UAVPLAN_{name.upper()}` | {shown} | {info.description} |")
    return "\n".join(rows)


def rendered(doc: str) -> str:
    """``doc`` with the text between the settings markers replaced by :func:`table`."""
    head, _, rest = doc.partition(START)
    _, _, tail = rest.partition(END)
    return f"{head}{START}\n{table()}\n{END}{tail}"


if __name__ == "__main__":
    if len(sys.argv) > 1:
        path = Path(sys.argv[1])
        path.write_text(rendered(path.read_text()))
    else:
        print(table())
