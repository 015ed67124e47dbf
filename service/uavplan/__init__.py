"""uavplan: receding-horizon UAV path planning on quadratic Bézier segments.

The planning core is Rust (``uavplan._core``); this package is a thin layer
that turns Python values into the core's JSON documents and the answers into
result objects with numpy arrays. Units: metres, seconds, m/s, joules.
"""

from __future__ import annotations

from uavplan._api import (
    Aircraft,
    DynamicObstacle,
    InfeasibleError,
    InvalidInputError,
    Limits,
    MissionResult,
    PlanningError,
    SolverError,
    State,
    StaticObstacle,
    WindowResult,
    defaults,
    plan_full_knowledge,
    plan_mission,
    plan_window,
    trap_scenarios,
)

__all__ = [
    "Aircraft",
    "DynamicObstacle",
    "InfeasibleError",
    "InvalidInputError",
    "Limits",
    "MissionResult",
    "PlanningError",
    "SolverError",
    "State",
    "StaticObstacle",
    "WindowResult",
    "defaults",
    "plan_full_knowledge",
    "plan_mission",
    "plan_window",
    "trap_scenarios",
]
