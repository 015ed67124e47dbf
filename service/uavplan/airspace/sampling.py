"""A planned path as a polyline that stays within a stated distance of its curves.

A quadratic Bézier B has the constant second derivative B'' = 2(P0 − 2P1 + P2). The chord
over a parameter interval of width h differs from the curve by at most |B''|·h²/8 (the error of
linear interpolation of a function whose second derivative is bounded by |B''|). So n pieces
with |B''|/(8n²) ≤ tolerance keep every point of the curve within ``tolerance`` of the
polyline, and every vertex of the polyline lies on the curve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PathPoint:
    """A point of the path: mission time, s, local east and north, m, and whether it is a joint
    (a segment's start or end)."""

    t: float
    x: float
    y: float
    joint: bool = False


def pieces(control_points: Sequence[Sequence[float]], tolerance: float) -> int:
    """Chords a segment needs to stay within ``tolerance`` of its curve."""
    (x0, y0), (x1, y1), (x2, y2) = (tuple(p) for p in control_points)
    second = 2.0 * math.hypot(x0 - 2 * x1 + x2, y0 - 2 * y1 + y2)
    return max(1, math.ceil(math.sqrt(second / (8.0 * tolerance))))


def point(control_points: Sequence[Sequence[float]], s: float) -> tuple[float, float]:
    """B(s) of a quadratic Bézier."""
    (x0, y0), (x1, y1), (x2, y2) = (tuple(p) for p in control_points)
    a, b, c = (1 - s) ** 2, 2 * s * (1 - s), s * s
    return a * x0 + b * x1 + c * x2, a * y0 + b * y1 + c * y2


def sample_path(segments: Sequence[dict[str, Any]], tolerance: float) -> list[PathPoint]:
    """The path's polyline, in time order: each segment's start, then its chord ends."""
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be a positive finite number, got {tolerance!r}")
    out: list[PathPoint] = []
    for seg in segments:
        cp = seg["control_points"]
        t0, t1 = float(seg["start_time"]), float(seg["end_time"])
        n = pieces(cp, tolerance)
        first = 1 if out else 0
        for k in range(first, n + 1):
            s = k / n
            x, y = point(cp, s)
            out.append(PathPoint(t0 + s * (t1 - t0), x, y, k in (0, n)))
    return out
