"""uavplan: receding-horizon UAV path planning on quadratic Bézier segments.

The planning core is Rust (``uavplan._core``); this package is a thin layer
that turns Python values into the core's documents. The results
(``WindowResult``, ``MissionResult``, with numpy getters, and the
``PlannedPath`` that each result is and its ``backup`` is) and the exceptions
are the core's own classes. Units: metres, seconds, m/s, joules.
``load`` reads a QGroundControl, WPL or GeoJSON mission file and ``export`` writes a mission in
the airspace's formats (GeoJSON, QGroundControl, WPL, ASTM
F3548), in WGS84 from a named origin (:mod:`uavplan.airspace`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from uavplan._api import (
    Aircraft,
    DynamicObstacle,
    Limits,
    State,
    StaticObstacle,
    defaults,
    plan_fleet_mission,
    plan_fleet_window,
    plan_full_knowledge,
    plan_mission,
    plan_window,
    trap_scenarios,
)
from uavplan._core import (
    DeadlineError,
    InfeasibleError,
    InvalidInputError,
    MissionResult,
    PlannedPath,
    Planner,
    PlanningError,
    SolverError,
    WindowResult,
)

if TYPE_CHECKING:
    from uavplan.airspace import GeoFrame, GeoInputError
    from uavplan.airspace import export_mission as export
    from uavplan.airspace import load_mission as load

#: Names served by :mod:`uavplan.airspace`, loaded on first use: its libraries (shapely,
#: uas-standards, pymap3d) take about as long to import as the rest of the package.
_AIRSPACE = {
    "GeoFrame": "GeoFrame",
    "GeoInputError": "GeoInputError",
    "export": "export_mission",
    "load": "load_mission",
}


def __getattr__(name: str) -> Any:
    if name in _AIRSPACE:
        from uavplan import airspace

        return getattr(airspace, _AIRSPACE[name])
    raise AttributeError(f"module 'uavplan' has no attribute {name!r}")


__all__ = [
    "Aircraft",
    "DeadlineError",
    "DynamicObstacle",
    "GeoFrame",
    "GeoInputError",
    "InfeasibleError",
    "InvalidInputError",
    "Limits",
    "MissionResult",
    "PlannedPath",
    "Planner",
    "PlanningError",
    "SolverError",
    "State",
    "StaticObstacle",
    "WindowResult",
    "defaults",
    "export",
    "load",
    "plan_fleet_mission",
    "plan_fleet_window",
    "plan_full_knowledge",
    "plan_mission",
    "plan_window",
    "trap_scenarios",
]
