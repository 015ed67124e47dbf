"""Service settings from environment variables (prefix ``UAVPLAN_``).

=====================================  ===========  ==========================================
Variable                               Default      Meaning
=====================================  ===========  ==========================================
``UAVPLAN_API_KEY``                    unset        if set, ``X-API-Key`` must match (401 else);
                                                    ``/healthz`` ``/readyz`` ``/docs`` stay open
``UAVPLAN_MAX_OBSTACLES``              5000         static + dynamic obstacles per request
``UAVPLAN_MAX_BODY_BYTES``             2000000      larger request bodies get 413
``UAVPLAN_DEFAULT_TIME_BUDGET_MS``     1000         ``POST /plan`` budget when none is given
``UAVPLAN_MAX_TIME_BUDGET_MS``         10000        cap on a requested ``/plan`` budget
``UAVPLAN_DEFAULT_MISSION_BUDGET_MS``  20000        ``POST /missions`` budget when none is given
``UAVPLAN_MAX_MISSION_BUDGET_MS``      60000        cap on a requested mission budget
``UAVPLAN_SOLVER_THREADS``             CPU count    concurrent solves per worker process
``UAVPLAN_CORS_ORIGINS``               empty (off)  comma-separated allowed origins, or ``*``
``UAVPLAN_HOST`` / ``PORT``            127.0.0.1 /  bind address of ``uavplan serve``
                                       8000
``UAVPLAN_WORKERS``                    1            uvicorn worker processes
=====================================  ===========  ==========================================
"""

from __future__ import annotations

import os

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="UAVPLAN_", extra="ignore")

    api_key: str | None = None
    max_obstacles: int = Field(default=5000, ge=0)
    max_body_bytes: int = Field(default=2_000_000, ge=1)
    default_time_budget_ms: float = Field(default=1000.0, gt=0)
    max_time_budget_ms: float = Field(default=10_000.0, gt=0)
    default_mission_budget_ms: float = Field(default=20_000.0, gt=0)
    max_mission_budget_ms: float = Field(default=60_000.0, gt=0)
    solver_threads: int = Field(default_factory=lambda: os.cpu_count() or 1, ge=1)
    cors_origins: str = ""
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    workers: int = Field(default=1, ge=1)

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
