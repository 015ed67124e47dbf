"""Independent pairwise verifier of fleets, and of keep-out discs that grow.

Like :mod:`bench.verifier` (whose exact closest approach it uses), this
module shares no code with the planner: it is an oracle for the planner's
fleet answers. It reads only the answer documents (segment control points
and start times) and checks, for every pair of aircraft whose altitude bands
overlap, the exact closest approach of every time-aligned pair of segments,
backups included:

* Each aircraft's **timeline** is what it flew (``segments``) then what it
  is left committed to (``backup``), whose last ``backup_lap`` segments are a
  closed lap flown again and again. A timeline without a lap ends with its
  last segment (the aircraft arrived and left the airspace).
* Two segments flown over the same interval ``[s, s + T]`` are both
  quadratic Beziers in the same parameter, so their difference is the
  quadratic Bezier of the control-point differences, and its least norm is
  exact (:func:`bench.verifier._min_norm_bezier`). Dense sampling of the
  true distance cross-checks it.
* Once both are in their laps, the pair repeats with period
  ``lcm(La, Lb) * T``; the check runs to the later lap start plus that
  period, which covers every later instant. Independently of that argument,
  :func:`pair_separation` can be asked for more periods.

:func:`growing_clearance` is the oracle for radii that grow: the least of
``|B(t) - c(t)| - (r + g * t)`` over a segment, by dense sampling refined by
a bounded scalar minimisation around each low sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from bench.verifier import _min_norm_bezier, bezier_eval

#: Time-grid tolerance: two segments start together when their start times differ by less.
SLOT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Timeline:
    """One aircraft's segments by slot: ``cps[k]`` is flown over ``[t0 + k T, t0 + (k+1) T]``."""

    t0: float
    segment_time: float
    cps: np.ndarray
    lap: int

    def slots(self) -> int:
        return len(self.cps)

    def at(self, k: int) -> np.ndarray | None:
        """Control points of slot ``k`` (laps repeating), or None once it has ended."""
        n = len(self.cps)
        if k < 0:
            return None
        if k < n:
            return self.cps[k]
        if self.lap == 0:
            return None
        return self.cps[n - self.lap + (k - n) % self.lap]


def timeline(answer: Mapping[str, Any], segment_time: float) -> Timeline | None:
    """An aircraft's flown segments then its backup (a fleet mission's per-aircraft answer, or a
    fleet window's, whose ``segments`` are what it is committed to)."""
    segs = list(answer.get("segments", [])) + list(answer.get("backup", []))
    if not segs:
        return None
    cps = np.array([s["control_points"] for s in segs], dtype=float)
    t0 = float(segs[0]["start_time"])
    for k, s in enumerate(segs):
        if abs(float(s["start_time"]) - (t0 + k * segment_time)) > SLOT_TOLERANCE * (1 + abs(t0)):
            raise AssertionError(f"segment {k} starts at {s['start_time']}, not on the grid from {t0}")
    lap = int(answer.get("backup_lap", 0)) if answer.get("backup") else 0
    return Timeline(t0, segment_time, cps, lap)


@dataclass(frozen=True)
class Approach:
    distance: float
    time: float
    sampled: float


def pair_separation(a: Timeline, b: Timeline, extra_periods: int = 0) -> Approach | None:
    """The least distance between two aircraft while both fly, exact per aligned slot, with the
    densely sampled least distance beside it; None when they never fly together."""
    dt = a.segment_time
    shift = (b.t0 - a.t0) / dt
    if abs(shift - round(shift)) > SLOT_TOLERANCE:
        raise AssertionError("the two timelines are not on one grid")
    off = int(round(shift))  # slot k of a is slot k - off of b
    end_a = a.slots() if a.lap == 0 else None
    end_b = b.slots() + off if b.lap == 0 else None
    if end_a is not None or end_b is not None:
        last = min(x for x in (end_a, end_b) if x is not None)
    else:
        lap_start = max(a.slots() - a.lap, b.slots() - b.lap + off)
        last = lap_start + math.lcm(a.lap, b.lap) * (1 + extra_periods)
    ks = [k for k in range(max(0, off), last) if a.at(k) is not None and b.at(k - off) is not None]
    if not ks:
        return None
    qa = np.array([a.at(k) for k in ks])
    qb = np.array([b.at(k - off) for k in ks])
    d, t = _min_norm_bezier(qa - qb)
    i = int(np.argmin(d))
    ts = np.linspace(0.0, 1.0, 201)
    sampled = min(
        float(
            np.min(
                np.linalg.norm(bezier_eval(qa[j : j + 1], ts)[0] - bezier_eval(qb[j : j + 1], ts)[0], axis=1)
            )
        )
        for j in range(len(ks))
    )
    return Approach(float(d[i]), a.t0 + (ks[i] + float(t[i])) * dt, sampled)


def _bands_overlap(a: Sequence[float] | None, b: Sequence[float] | None) -> bool:
    return a is None or b is None or (a[0] <= b[1] and b[0] <= a[1])


@dataclass(frozen=True)
class FleetVerdict:
    min_separation: float
    pair: tuple[str, str] | None
    losses: list[tuple[str, str, float, float]]
    sampled_disagreement: float


def verify_fleet(
    answers: Sequence[Mapping[str, Any]],
    separation: float,
    segment_time: float,
    altitudes: Mapping[str, Sequence[float] | None] | None = None,
    extra_periods: int = 0,
) -> FleetVerdict:
    """Every pair of aircraft (by ``id``) whose bands overlap, checked for separation loss; a loss
    is a pair that comes closer than ``separation`` (less a 1e-6 m rounding allowance)."""
    lines = {a["id"]: timeline(a, segment_time) for a in answers}
    alt = altitudes or {}
    best, pair, losses, disagreement = math.inf, None, [], 0.0
    ids = list(lines)
    for i, ia in enumerate(ids):
        for ib in ids[i + 1 :]:
            la, lb = lines[ia], lines[ib]
            if la is None or lb is None or not _bands_overlap(alt.get(ia), alt.get(ib)):
                continue
            ap = pair_separation(la, lb, extra_periods)
            if ap is None:
                continue
            disagreement = max(disagreement, ap.distance - ap.sampled)
            if ap.distance < best:
                best, pair = ap.distance, (ia, ib)
            if ap.distance < separation - 1e-6:
                losses.append((ia, ib, ap.distance, ap.time))
    return FleetVerdict(best, pair, losses, disagreement)


def growing_clearance(
    control_points: Any,
    start_time: float,
    segment_time: float,
    center: Sequence[float],
    velocity: Sequence[float],
    radius: float,
    growth: float,
    samples: int = 2000,
) -> float:
    """Least of ``|B(t) - c(t)| - (radius + growth * max(0, t))`` over the segment (mission time
    ``t``), by dense sampling refined around the lowest samples."""
    cp = np.asarray(control_points, dtype=float).reshape(1, 3, 2)
    c, v = np.asarray(center, dtype=float), np.asarray(velocity, dtype=float)

    def gap(s: float | np.ndarray) -> Any:
        s_arr = np.atleast_1d(np.asarray(s, dtype=float))
        t = start_time + s_arr * segment_time
        p = bezier_eval(cp, s_arr)[0]
        d = np.linalg.norm(p - (c + v * t[:, None]), axis=1)
        return d - (radius + growth * np.maximum(t, 0.0))

    ss = np.linspace(0.0, 1.0, samples + 1)
    g = gap(ss)
    best = float(np.min(g))
    h = 1.0 / samples
    for j in np.argsort(g)[:3]:
        lo, hi = max(0.0, ss[j] - h), min(1.0, ss[j] + h)
        r = minimize_scalar(
            lambda s: float(gap(s)[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
        )
        best = min(best, float(r.fun))
    return best
