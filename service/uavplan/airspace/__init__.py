"""The airspace's own formats: a WGS84 frame for local plans, and exports of a planned mission as
GeoJSON, QGroundControl ``.plan``, ``QGC WPL 110`` and ASTM F3548-21 operational-intent volumes.

The planner works in local metres east and north of an origin; :class:`GeoFrame` maps them to
latitude and longitude through pymap3d's east-north-up tangent plane. A geographic scenario
(``origin``, {``lat``, ``lon``} positions, GeoJSON no-fly zones) is made local by
:func:`uavplan.airspace.document.localise`. Waypoint routes and file imports are not built yet
(issue 19).
"""

from uavplan.airspace.exports import FORMATS, ExportOptions, export_mission
from uavplan.airspace.frame import GeoFrame, GeoInputError

__all__ = ["FORMATS", "ExportOptions", "GeoFrame", "GeoInputError", "export_mission"]
