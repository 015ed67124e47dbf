"""The airspace's own formats: a WGS84 frame for local plans, and exports of a planned mission as
GeoJSON, QGroundControl ``.plan``, ``QGC WPL 110`` and ASTM F3548-21 operational-intent volumes.

The planner works in local metres east and north of an origin; :class:`GeoFrame` maps them to
latitude and longitude through pymap3d's east-north-up tangent plane. A geographic scenario
(``origin``, {``lat``, ``lon``} positions, GeoJSON no-fly zones, waypoints) is made local by
:func:`uavplan.airspace.document.localise`; :func:`load_mission` reads QGroundControl, WPL and
GeoJSON mission files as such documents.
"""

import warnings
from pathlib import Path
from typing import Any

from uavplan.airspace import imports
from uavplan.airspace.exports import FORMATS, ExportOptions, export_mission
from uavplan.airspace.frame import GeoFrame, GeoInputError


def load_mission(path: str | Path) -> dict[str, Any]:
    """The mission in ``path`` as a scenario document: a QGroundControl ``.plan``, a ``QGC WPL 110``
    file, a GeoJSON FeatureCollection or a scenario JSON (:mod:`uavplan.airspace.imports`). What an
    import does not carry over is a Python warning. Raises :class:`GeoInputError` naming the field."""
    imported = imports.load(path)
    for message in imported.warnings:
        warnings.warn(message, stacklevel=2)
    return imported.scenario


__all__ = [
    "FORMATS",
    "ExportOptions",
    "GeoFrame",
    "GeoInputError",
    "export_mission",
    "imports",
    "load_mission",
]
