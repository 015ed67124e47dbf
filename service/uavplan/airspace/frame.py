"""A local east-north-up tangent plane at a WGS84 origin, through pymap3d.

The planner's x is metres east of the origin and y metres north, in the plane tangent to the
WGS84 ellipsoid there. A point of a plan at height ``up`` above that plane maps to latitude,
longitude and ellipsoidal altitude by pymap3d's ``enu2geodetic`` (exact, no small-angle formula),
and back by ``geodetic2enu``.

The plane is not the ground: a point d metres away along the plane lies d²/2R above the
ellipsoid (about 8 m at 10 km). The planner is horizontal, so what matters is how far a plane
distance differs from the geodesic distance on the ellipsoid; :meth:`GeoFrame.plane_error`
measures it, and :data:`PLANE_TOLERANCE_M` is where a mission is warned about.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymap3d
from pymap3d.vincenty import vdist

#: How far, m, a plane distance from the origin may differ from the geodesic distance before a
#: mission is warned that the tangent plane distorts it.
PLANE_TOLERANCE_M = 1.0
#: The Earth's mean radius, m: a distance flown at height h is (R + h)/R times the geodesic one
#: on the ellipsoid below it.
MEAN_RADIUS_M = 6_371_008.8


class GeoInputError(ValueError):
    """A geographic input out of range; ``field`` names it and ``reason`` says why."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"invalid {field}: {reason}")
        self.field = field
        self.reason = reason


def _check(field: str, value: float, bound: float) -> float:
    if not math.isfinite(value) or abs(value) > bound:
        raise GeoInputError(field, f"must be a finite number in [-{bound:g}, {bound:g}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class GeoFrame:
    """The tangent plane at ``lat``, ``lon`` (degrees) and ``alt`` (m above the WGS84 ellipsoid)."""

    lat: float
    lon: float
    alt: float = 0.0

    @staticmethod
    def parse(origin: object, field: str = "origin") -> GeoFrame:
        """An origin given as [lat, lon], [lat, lon, alt] or {"lat", "lon", "alt"?}."""
        if isinstance(origin, dict):
            unknown = set(origin) - {"lat", "lon", "alt"}
            if unknown:
                raise GeoInputError(f"{field}.{sorted(unknown)[0]}", "unknown field (lat, lon, alt)")
            if "lat" not in origin or "lon" not in origin:
                raise GeoInputError(field, "needs lat and lon")
            values = [origin["lat"], origin["lon"], origin.get("alt", 0.0)]
        elif isinstance(origin, list | tuple) and len(origin) in (2, 3):
            values = [*origin, 0.0][:3]
        else:
            raise GeoInputError(field, "must be [lat, lon], [lat, lon, alt] or {lat, lon, alt}")
        for name, v in zip(("lat", "lon", "alt"), values, strict=True):
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise GeoInputError(f"{field}.{name}", f"must be a number, got {v!r}")
        return GeoFrame(
            _check(f"{field}.lat", values[0], 90.0),
            _check(f"{field}.lon", values[1], 180.0),
            _check(f"{field}.alt", values[2], 1e5),
        )

    def to_geo(self, east: float, north: float, up: float = 0.0) -> tuple[float, float, float]:
        """(lat, lon, alt) of a local point, degrees and m above the ellipsoid."""
        lat, lon, alt = pymap3d.enu2geodetic(east, north, up, self.lat, self.lon, self.alt)
        return float(lat), float(lon), float(alt)

    def to_local(self, lat: float, lon: float, alt: float | None = None) -> tuple[float, float, float]:
        """(east, north, up) of a geographic point, m; ``alt`` defaults to the origin's."""
        e, n, u = pymap3d.geodetic2enu(
            lat, lon, self.alt if alt is None else alt, self.lat, self.lon, self.alt
        )
        return float(e), float(n), float(u)

    def to_local_many(self, lats: Sequence[float], lons: Sequence[float]) -> list[tuple[float, float]]:
        """(east, north) of many geographic points at the origin's altitude, m, in one vectorised
        pymap3d call."""
        e, n, _ = pymap3d.geodetic2enu(
            np.asarray(lats, dtype=float),
            np.asarray(lons, dtype=float),
            self.alt,
            self.lat,
            self.lon,
            self.alt,
        )
        return [(float(x), float(y)) for x, y in zip(np.atleast_1d(e), np.atleast_1d(n), strict=True)]

    def plane_error(self, east: float, north: float) -> float:
        """How far, m, the plane distance of a local point from the origin differs from the
        geodesic distance of its geographic position from the origin's, scaled up to the origin's
        altitude (so that only the plane's distortion is measured, not the height)."""
        lat, lon, _ = self.to_geo(east, north)
        geodesic, _ = vdist(self.lat, self.lon, lat, lon)
        at_height = float(geodesic) * (1.0 + self.alt / MEAN_RADIUS_M)
        return abs(math.hypot(east, north) - at_height)
