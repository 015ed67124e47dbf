"""Independent dense verifier for chains of quadratic Bezier segments.

This module shares no code with the planner, on purpose: it is an oracle for
the planner's answers, so a bug in the core cannot hide in both. (The fields
it is given do come from the core's one scenario generator, through
``uavplan.scenarios``; a field is input, not something checked here.) It
checks a committed path against a scenario document in continuous time:

* clearance to static circles and to moving circles (centre ``c + v * t`` in
  mission time), by dense sampling *and* by the exact closest approach of
  each (segment, obstacle) pair;
* curvature against ``1 / min_turn_radius``, by dense sampling and by the
  exact maximum of each segment;
* arc length of each segment (closed form) against ``[min_length,
  max_length]``;
* C0/C1 continuity between segments, the start point (and start velocity when
  the scenario gives one), contiguous segment times and the arrival error at
  the goal;
* on request, the instantaneous speed ``|B'(t)| / T`` of every segment against
  ``[min_length, max_length] / segment_time`` (exact: ``|B'|`` is the norm of
  an affine function of ``t``), and that the whole path stays inside a disk
  (the sensed space of a backup), by the exact farthest point of each segment.

It also gives the smallest closed holding pattern the limits admit, from its
geometry alone (:func:`smallest_holding_pattern`), and so the planner's
documented default field of view (:func:`default_field_of_view`).

Conventions: ``B(t) = (1-t)^2 P0 + 2(1-t)t P1 + t^2 P2`` with ``t`` in
``[0, 1]``; segment ``i`` is flown during ``[start_times[i], start_times[i] +
segment_times[i]]`` and the physical velocity is ``B'(t) / segment_time``.
Control points are an array of shape ``(n, 3, 2)``.

Exact closest approach. For a fixed point ``c`` the squared distance
``|B(t) - c|^2`` is a quartic in ``t``; its minimum on ``[0, 1]`` is at an end
point or at a real root of the cubic derivative. For a moving obstacle the
centre is linear in ``t`` within one segment, and a linear function is a
degree-elevated quadratic Bezier, so ``B(t) - c(t)`` is again a quadratic
Bezier with control points ``P0 - c(s)``, ``P1 - (c(s) + c(s + T)) / 2`` and
``P2 - c(s + T)``; the same minimisation to the origin applies.

Exact curvature. With ``a = P1 - P0``, ``b = P2 - P1`` and ``w(t) = (1-t) a +
t b`` (so ``B'(t) = 2 w(t)``), ``k(t) = |a x b| / (2 |w(t)|^3)``; the maximum is
at the minimum of ``|w|``, the distance from the origin to the segment
``[a, b]``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import integrate

__all__ = [
    "DEFAULT_LIMITS",
    "Aircraft",
    "Tolerances",
    "VerificationReport",
    "arc_length",
    "bezier_eval",
    "closest_approach_moving",
    "closest_approach_static",
    "curvature",
    "default_field_of_view",
    "drag",
    "efficiency",
    "farthest_from",
    "max_curvature_exact",
    "metrics",
    "mission_arrays",
    "optimal_energy_per_metre",
    "relative_moving_bezier",
    "segment_energy",
    "smallest_holding_pattern",
    "speed_range_exact",
    "verify_mission",
    "verify_path",
]

DEFAULT_LIMITS: dict[str, float] = {
    "segment_time": 1.0,
    "min_length": 10.0,
    "max_length": 15.0,
    "min_turn_radius": 5.0,
}


# ---------------------------------------------------------------------------
# Bezier primitives
# ---------------------------------------------------------------------------


def _as_control_points(control_points: Any) -> np.ndarray:
    cp = np.asarray(control_points, dtype=float)
    if cp.ndim == 2 and cp.shape == (3, 2):
        cp = cp[None]
    if cp.ndim != 3 or cp.shape[1:] != (3, 2):
        raise ValueError(f"control points must have shape (n, 3, 2), got {cp.shape}")
    return cp


def bezier_eval(control_points: Any, t: Any) -> np.ndarray:
    """Points ``B(t)``; ``control_points`` (n, 3, 2), ``t`` (S,) -> (n, S, 2)."""
    cp = _as_control_points(control_points)
    t = np.asarray(t, dtype=float)[None, :, None]
    p0, p1, p2 = (cp[:, k, None, :] for k in range(3))
    return (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2


def _bezier_derivative(cp: np.ndarray, t: np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=float)[None, :, None]
    p0, p1, p2 = (cp[:, k, None, :] for k in range(3))
    return 2 * (1 - t) * (p1 - p0) + 2 * t * (p2 - p1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def curvature(control_points: Any, t: Any) -> np.ndarray:
    """Unsigned curvature ``|a x b| / (2 |w(t)|^3)`` at parameters ``t``.

    Returns (n, S); ``inf`` where the derivative vanishes on a bent curve.
    """
    cp = _as_control_points(control_points)
    a = cp[:, 1] - cp[:, 0]
    b = cp[:, 2] - cp[:, 1]
    t = np.asarray(t, dtype=float)[None, :, None]
    w = (1 - t) * a[:, None, :] + t * b[:, None, :]
    num = np.abs(_cross(a, b))[:, None]
    den = 2 * np.linalg.norm(w, axis=-1) ** 3
    with np.errstate(divide="ignore", invalid="ignore"):
        k = num / den
    k = np.where(den > 0, k, np.where(num > 0, np.inf, 0.0))
    return k


def max_curvature_exact(control_points: Any) -> tuple[np.ndarray, np.ndarray]:
    """Exact maximum curvature of each segment and the parameter where it is.

    A zero of ``w`` strictly inside ``(0, 1)`` is a cusp (the curve reverses)
    and counts as infinite curvature even for a collinear curve.
    """
    cp = _as_control_points(control_points)
    a = cp[:, 1] - cp[:, 0]
    b = cp[:, 2] - cp[:, 1]
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(dd > 0, -np.einsum("ij,ij->i", a, d) / dd, 0.0)
    ts = np.clip(ts, 0.0, 1.0)
    wmin = np.linalg.norm(a + ts[:, None] * d, axis=1)
    cr = np.abs(_cross(a, b))
    scale = np.maximum(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1))
    tiny = 1e-14 * np.maximum(scale, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = cr / (2 * wmin**3)
    zero = wmin <= tiny
    interior = (ts > 0) & (ts < 1)
    k = np.where(zero, np.where((cr > 0) | interior, np.inf, 0.0), k)
    return k, ts


def speed_range_exact(control_points: Any, segment_time: Any = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Exact least and greatest instantaneous speed ``|B'(t)| / T`` of each segment, shape (n,) each.

    ``B'(t) = 2 w(t)`` with ``w`` running straight from ``a`` to ``b``, so the greatest ``|w|`` is
    at an end and the least is the distance from the origin to the segment ``[a, b]``.
    """
    cp = _as_control_points(control_points)
    tt = np.broadcast_to(np.asarray(segment_time, dtype=float), (len(cp),))
    a = cp[:, 1] - cp[:, 0]
    b = cp[:, 2] - cp[:, 1]
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(dd > 0, -np.einsum("ij,ij->i", a, d) / dd, 0.0)
    ts = np.clip(ts, 0.0, 1.0)
    slowest = 2.0 * np.linalg.norm(a + ts[:, None] * d, axis=1) / tt
    fastest = 2.0 * np.maximum(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)) / tt
    return slowest, fastest


def arc_length(control_points: Any) -> np.ndarray:
    """Closed-form arc length of each segment, shape (n,).

    ``L = 2 * integral_0^1 |a + t d| dt`` with ``d = b - a``; with ``s = t + a.d
    / |d|^2`` and ``h = |a x d| / |d|^2`` the integrand is ``|d| sqrt(s^2 +
    h^2)``, whose antiderivative is ``(s sqrt(s^2 + h^2) + h^2 asinh(s / h)) /
    2``.
    """
    cp = _as_control_points(control_points)
    a = cp[:, 1] - cp[:, 0]
    b = cp[:, 2] - cp[:, 1]
    d = b - a
    out = np.empty(len(cp))
    for i in range(len(cp)):
        ai, di = a[i], d[i]
        dd = float(di @ di)
        aa = float(ai @ ai)
        if dd <= 1e-24 * max(aa, 1e-300):
            out[i] = 2.0 * math.sqrt(aa)  # w constant (straight, uniform speed)
            continue
        nd = math.sqrt(dd)
        s0 = float(ai @ di) / dd
        s1 = s0 + 1.0
        h = abs(float(ai[0] * di[1] - ai[1] * di[0])) / dd

        def prim(s: float, h: float = h) -> float:
            r = math.hypot(s, h)
            v = s * r
            if h > 0:
                v += h * h * math.asinh(s / h)
            return 0.5 * v

        out[i] = 2.0 * nd * (prim(s1) - prim(s0))
    return out


def _arc_length_quad(cp: np.ndarray) -> np.ndarray:
    """Arc length by adaptive quadrature (cross-check of the closed form)."""
    out = np.empty(len(cp))
    for i, seg in enumerate(cp):
        a = seg[1] - seg[0]
        d = (seg[2] - seg[1]) - a

        def speed(t: float, a: np.ndarray = a, d: np.ndarray = d) -> float:
            return 2.0 * math.hypot(a[0] + t * d[0], a[1] + t * d[1])

        out[i] = integrate.quad(speed, 0.0, 1.0, epsabs=1e-13, epsrel=1e-13)[0]
    return out


# ---------------------------------------------------------------------------
# Exact closest approach
# ---------------------------------------------------------------------------


def _poly_parts(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Power basis ``q0 + q1 t + q2 t^2`` of Bezier control points (N, 3, 2)."""
    return q[:, 0], 2.0 * (q[:, 1] - q[:, 0]), q[:, 0] - 2.0 * q[:, 1] + q[:, 2]


def _min_norm_bezier(q: np.ndarray, largest: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Exact ``min_t |Q(t)|`` over ``[0, 1]`` for quadratic Beziers (N, 3, 2).

    Candidates are the end points and the real parts of all roots of the cubic
    ``d/dt |Q|^2 / 2``, each polished by Newton steps (toward minima); the
    smallest value of the quartic over the candidates is returned with its
    parameter, or with ``largest`` the greatest (``max_t |Q(t)|``).
    """
    q = np.asarray(q, dtype=float).reshape(-1, 3, 2)
    n = len(q)
    q0, q1, q2 = _poly_parts(q)
    dot = np.einsum
    c3 = 2.0 * dot("ij,ij->i", q2, q2)
    c2 = 3.0 * dot("ij,ij->i", q1, q2)
    c1 = dot("ij,ij->i", q1, q1) + 2.0 * dot("ij,ij->i", q2, q0)
    c0 = dot("ij,ij->i", q1, q0)
    coef = np.stack([c3, c2, c1, c0], axis=1)
    scale = np.max(np.abs(coef), axis=1)
    roots = np.full((n, 3), 0.5, dtype=complex)
    generic = np.abs(c3) > 1e-9 * np.maximum(scale, 1e-300)
    if np.any(generic):
        g = np.nonzero(generic)[0]
        comp = np.zeros((len(g), 3, 3))
        comp[:, 0, :] = -coef[g, 1:] / c3[g, None]
        comp[:, 1, 0] = 1.0
        comp[:, 2, 1] = 1.0
        roots[g] = np.linalg.eigvals(comp)
    for i in np.nonzero(~generic)[0]:
        r = np.roots(np.trim_zeros(coef[i], "f")) if scale[i] > 0 else []
        roots[i, : len(r)] = r[:3]
    cand = np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), np.clip(roots.real, 0.0, 1.0)], axis=1)

    def dfun(t: np.ndarray) -> np.ndarray:
        return ((c3[:, None] * t + c2[:, None]) * t + c1[:, None]) * t + c0[:, None]

    def ddfun(t: np.ndarray) -> np.ndarray:
        return (3 * c3[:, None] * t + 2 * c2[:, None]) * t + c1[:, None]

    polish = cand[:, 2:].copy()
    for _ in range(4):
        dd = ddfun(polish)
        ok = dd > 0
        step = np.where(ok, dfun(polish) / np.where(ok, dd, 1.0), 0.0)
        polish = np.clip(polish - step, 0.0, 1.0)
    cand = np.concatenate([cand, polish], axis=1)
    pts = q0[:, None, :] + q1[:, None, :] * cand[:, :, None] + q2[:, None, :] * cand[:, :, None] ** 2
    d2 = np.einsum("ijk,ijk->ij", pts, pts)
    k = np.argmax(d2, axis=1) if largest else np.argmin(d2, axis=1)
    rows = np.arange(n)
    return np.sqrt(d2[rows, k]), cand[rows, k]


def closest_approach_static(control_points: Any, center: Any) -> tuple[np.ndarray, np.ndarray]:
    """Exact minimum distance from each segment to a fixed point, and its ``t``."""
    cp = _as_control_points(control_points)
    c = np.asarray(center, dtype=float).reshape(1, 1, 2)
    return _min_norm_bezier(cp - c)


def farthest_from(control_points: Any, center: Any) -> tuple[np.ndarray, np.ndarray]:
    """Exact maximum distance from each segment to a fixed point, and its ``t``."""
    cp = _as_control_points(control_points)
    c = np.asarray(center, dtype=float).reshape(1, 1, 2)
    return _min_norm_bezier(cp - c, largest=True)


def relative_moving_bezier(
    control_points: Any,
    start_times: Any,
    segment_times: Any,
    center: Any,
    velocity: Any,
) -> np.ndarray:
    """Control points of ``B_i(t) - c(s_i + t T_i)`` for a linearly moving centre."""
    cp = _as_control_points(control_points)
    s = np.asarray(start_times, dtype=float).reshape(-1)
    tt = np.broadcast_to(np.asarray(segment_times, dtype=float), s.shape)
    c = np.asarray(center, dtype=float).reshape(2)
    v = np.asarray(velocity, dtype=float).reshape(2)
    ca = c + v * s[:, None]
    cb = c + v * (s + tt)[:, None]
    rel = cp.copy()
    rel[:, 0] -= ca
    rel[:, 1] -= 0.5 * (ca + cb)
    rel[:, 2] -= cb
    return rel


def closest_approach_moving(
    control_points: Any,
    start_times: Any,
    segment_times: Any,
    center: Any,
    velocity: Any,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact minimum distance from each segment to a moving point, and its ``t``."""
    rel = relative_moving_bezier(control_points, start_times, segment_times, center, velocity)
    return _min_norm_bezier(rel)


# ---------------------------------------------------------------------------
# Holding patterns
# ---------------------------------------------------------------------------


def _turned(u: np.ndarray, angle: float) -> np.ndarray:
    c, s_ = math.cos(angle), math.sin(angle)
    return np.array([c * u[0] - s_ * u[1], s_ * u[0] + c * u[1]])


def holding_lap(leg: float, sides: int, start: Any = (0.0, 0.0)) -> np.ndarray:
    """The closed lap of ``sides`` equal legs of length ``leg``, each turned 2 pi / sides left
    from the last, from ``start`` heading along +x: control points (sides, 3, 2). With equal
    durations consecutive segments share a leg (C1), and the displacements sum to zero, so the
    lap ends where it began with the velocity it began with."""
    legs = [_turned(np.array([leg, 0.0]), 2.0 * math.pi * k / sides) for k in range(sides + 1)]
    p0 = np.asarray(start, dtype=float)
    out = []
    for a, b in zip(legs[:-1], legs[1:], strict=True):
        out.append([p0, p0 + a, p0 + a + b])
        p0 = p0 + a + b
    return np.array(out)


def smallest_holding_pattern(limits: Mapping[str, Any] | None = None) -> tuple[int, float, float] | None:
    """The closed holding pattern of least extent the limits admit: ``(sides, leg, extent)``,
    where ``extent`` is how far the lap reaches from its centre (m); ``None`` when none fits.

    For ``N`` legs of length ``L`` turned by ``2h = 2 pi / N`` every segment is the same
    symmetric curve: its arc length is ``L`` times that of unit legs, its least turn radius
    ``L cos^2 h / sin h`` (at its middle, where ``|w| = L cos h``), its instantaneous speed runs
    from ``2 L cos h / T`` to ``2 L / T``. Each limit bounds ``L``; the extent grows with ``L``, so
    each ``N`` is taken at its least admissible ``L`` and the extent is measured on the lap built
    here (:func:`farthest_from`), for N from 3 to 24.
    """
    lim = dict(DEFAULT_LIMITS)
    lim.update(limits or {})
    names = ("segment_time", "min_length", "max_length", "min_turn_radius")
    t, lo_len, hi_len, r_turn = (float(lim[k]) for k in names)
    best: tuple[int, float, float] | None = None
    for n in range(3, 25):
        h = math.pi / n
        unit = arc_length(holding_lap(1.0, n)[:1])[0]
        lo = max(lo_len / unit, r_turn * math.sin(h) / math.cos(h) ** 2)
        hi = hi_len / unit
        if lim.get("instantaneous_speed_limits", False):
            lo = max(lo, (lo_len / t) * t / (2.0 * math.cos(h)))
            hi = min(hi, (hi_len / t) * t / 2.0)
        if lo > hi:
            continue
        lap = holding_lap(lo, n)
        centre = lap[:, 0].mean(axis=0)
        extent = float(farthest_from(lap, centre)[0].max())
        if best is None or extent < best[2]:
            best = (n, lo, extent)
    return best


def default_field_of_view(
    limits: Mapping[str, Any] | None = None, segments: int = 3, backup: bool = True
) -> float:
    """The planner's documented default field of view, m: ``segments * max_length`` (the farthest
    a window's plan reaches), plus, with backups, the diameter of the smallest holding pattern."""
    lim = dict(DEFAULT_LIMITS)
    lim.update(limits or {})
    reach = segments * float(lim["max_length"])
    pattern = smallest_holding_pattern(lim) if backup else None
    return reach + (2.0 * pattern[2] if pattern else 0.0)


# ---------------------------------------------------------------------------
# Aircraft energy model
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Aircraft:
    """Drag and propulsive-efficiency model of the paper (Sec. II.C.3)."""

    rho: float = 1.225
    f: float = 0.2
    W: float = 10.0
    b: float = 0.2
    e0: float = 0.9

    @property
    def k_p(self) -> float:
        return self.rho * self.f / (2.0 * self.W)

    @property
    def k_i(self) -> float:
        return 2.0 * self.W / (self.rho * self.b**2 * math.pi * self.e0)


def drag(v: Any, aircraft: Aircraft | None = None) -> np.ndarray:
    """``D(V) = k_p V^2 + k_i / V^2``."""
    ac = aircraft or Aircraft()
    v = np.asarray(v, dtype=float)
    with np.errstate(divide="ignore"):
        return ac.k_p * v**2 + ac.k_i / v**2


def efficiency(v: Any) -> np.ndarray:
    """Piecewise propulsive efficiency ``eta(V)`` of the paper."""
    v = np.asarray(v, dtype=float)
    mid = -0.0024 * v**3 + 0.084 * v**2 - 0.9 * v + 3.6
    return np.where(v <= 10.0, 0.06 * v, np.where(v < 20.0, mid, 1e-5))


def _d_over_eta(v: Any, aircraft: Aircraft | None = None) -> np.ndarray:
    return drag(v, aircraft) / efficiency(v)


def optimal_energy_per_metre(
    aircraft: Aircraft | None = None,
) -> tuple[float, float]:
    """``((D/eta)_opt, V_opt)``: the minimum of ``D/eta`` over speed."""
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(
        lambda v: float(_d_over_eta(v, aircraft)),
        bounds=(10.0, 19.999),
        method="bounded",
        options={"xatol": 1e-10},
    )
    low = float(_d_over_eta(10.0, aircraft))  # eta is linear below 10 m/s
    v_low = minimize_scalar(
        lambda v: float(_d_over_eta(v, aircraft)),
        bounds=(1e-3, 10.0),
        method="bounded",
        options={"xatol": 1e-10},
    )
    best = min((res.fun, res.x), (v_low.fun, v_low.x), (low, 10.0))
    return float(best[0]), float(best[1])


def _speed_crossings(seg: np.ndarray, duration: float, speeds: Sequence[float]):
    """Parameters in (0, 1) where the physical speed equals one of ``speeds``."""
    a = seg[1] - seg[0]
    d = (seg[2] - seg[1]) - a
    out = []
    for vv in speeds:
        # |2 (a + t d)| = vv * duration  <=>  |d|^2 t^2 + 2 a.d t + |a|^2 - r^2 = 0
        r2 = (0.5 * vv * duration) ** 2
        for root in np.roots([d @ d, 2 * (a @ d), a @ a - r2]):
            if abs(root.imag) < 1e-12 and 0.0 < root.real < 1.0:
                out.append(float(root.real))
    return sorted(out)


def segment_energy(
    control_points: Any,
    segment_time: float | Sequence[float] = 1.0,
    aircraft: Aircraft | None = None,
) -> np.ndarray:
    """Energy of each segment: ``integral over the arc of D/eta dx`` (J).

    The local speed is ``V(t) = |B'(t)| / segment_time``; the integral is
    ``int_0^1 (D/eta)(V(t)) |B'(t)| dt``, by adaptive quadrature split where the
    speed crosses the breakpoints of ``eta``.
    """
    cp = _as_control_points(control_points)
    tt = np.broadcast_to(np.asarray(segment_time, dtype=float), (len(cp),))
    out = np.empty(len(cp))
    for i, seg in enumerate(cp):
        a = seg[1] - seg[0]
        d = (seg[2] - seg[1]) - a
        dur = float(tt[i])

        def integrand(t: float, a=a, d=d, dur=dur) -> float:
            sp = 2.0 * math.hypot(a[0] + t * d[0], a[1] + t * d[1])
            if sp == 0.0:
                return 0.0
            return float(_d_over_eta(sp / dur, aircraft)) * sp

        pts = _speed_crossings(seg, dur, (10.0, 20.0))
        with warnings.catch_warnings():
            # Just below 20 m/s eta -> 0 and D/eta has an integrable 1/(20 - V)
            # singularity; quad copes but warns.
            warnings.simplefilter("ignore", integrate.IntegrationWarning)
            val = integrate.quad(
                integrand,
                0.0,
                1.0,
                points=pts or None,
                epsabs=1e-10,
                epsrel=1e-11,
                limit=200,
            )[0]
        out[i] = val
    return out


def metrics(
    control_points: Any,
    segment_time: float | Sequence[float] = 1.0,
    aircraft: Aircraft | None = None,
) -> dict[str, Any]:
    """Length (m), flight time (s) and energy (J) of a path, accurately."""
    cp = _as_control_points(control_points)
    lengths = arc_length(cp)
    energies = segment_energy(cp, segment_time, aircraft)
    tt = np.broadcast_to(np.asarray(segment_time, dtype=float), (len(cp),))
    return {
        "length": float(lengths.sum()),
        "time": float(tt.sum()),
        "energy": float(energies.sum()),
        "segment_lengths": lengths.tolist(),
        "segment_energies": energies.tolist(),
    }


# ---------------------------------------------------------------------------
# Verification
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerances:
    """Pass thresholds. Lengths in metres, times in seconds."""

    clearance: float = -1e-9  # min clearance must be >= this
    length: float = 1e-6  # segment arc length within [min - tol, max + tol]
    curvature_rel: float = 1e-6  # k <= (1 + rel) / min_turn_radius
    continuity: float = 1e-6  # C0 and C1 (parametric derivative) mismatch
    start: float = 1e-6  # |P0 of first segment - start|
    start_velocity: float = 1e-6  # m/s
    goal: float = 1e-6  # arrival error |last P2 - goal|
    time: float = 1e-9  # gaps between segment time intervals
    speed_rel: float = 1e-6  # instantaneous speed within [(1 - rel) v_min, (1 + rel) v_max]
    sensed: float = 1e-9  # how far a path may reach past the sensed disk, m


@dataclass
class VerificationReport:
    """Result of :func:`verify_path`. ``ok`` is true when nothing is violated."""

    n_segments: int
    min_clearance: float
    min_clearance_static: float
    min_clearance_dynamic: float
    min_clearance_dense: float
    worst_static: dict[str, Any] | None
    worst_dynamic: dict[str, Any] | None
    segment_min_clearance: list[float]
    max_curvature: float
    max_curvature_dense: float
    curvature_limit: float
    min_turn_radius_achieved: float
    segment_lengths: list[float]
    length_limits: tuple[float, float]
    max_c0_mismatch: float
    max_c1_mismatch: float
    start_error: float
    start_velocity_error: float | None
    arrival_error: float
    max_time_gap: float
    start_time: float
    end_time: float
    min_speed: float
    max_speed: float
    violations: list[str] = field(default_factory=list)
    #: How far the path reaches from the centre of ``sensed``, m (None when not asked).
    farthest_from_sensed_centre: float | None = None

    @property
    def ok(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ok"] = self.ok
        return d

    def summary(self) -> str:
        head = "OK" if self.ok else f"{len(self.violations)} violation(s)"
        return (
            f"{head}: {self.n_segments} segments, clearance "
            f"{self.min_clearance:.6g} m, max curvature {self.max_curvature:.6g} "
            f"(limit {self.curvature_limit:.6g}), lengths "
            f"[{min(self.segment_lengths, default=float('nan')):.6g}, "
            f"{max(self.segment_lengths, default=float('nan')):.6g}] m, arrival "
            f"error {self.arrival_error:.3g} m"
        )


def _parse_obstacles(obs: Sequence[Mapping[str, Any]] | None, moving: bool):
    obs = list(obs or [])
    c = np.array([o["center"] for o in obs], dtype=float).reshape(-1, 2)
    r = np.array([o["radius"] for o in obs], dtype=float).reshape(-1)
    if moving:
        v = np.array([o.get("velocity", (0.0, 0.0)) for o in obs], dtype=float)
        return c, r, v.reshape(-1, 2)
    return c, r


def verify_path(
    control_points: Any,
    start_times: Any = None,
    scenario: Mapping[str, Any] | None = None,
    *,
    segment_times: Any = None,
    start: Any = None,
    goal: Any = None,
    start_velocity: Any = None,
    static_obstacles: Sequence[Mapping[str, Any]] | None = None,
    dynamic_obstacles: Sequence[Mapping[str, Any]] | None = None,
    limits: Mapping[str, float] | None = None,
    samples_per_segment: int = 200,
    tolerances: Tolerances | None = None,
    check_goal: bool = True,
    check_start_time: bool = True,
    check_speeds: bool = False,
    sensed: tuple[Any, float] | None = None,
) -> VerificationReport:
    """Check a path against a scenario (dict) and/or explicit parts.

    Keyword parts override the scenario's fields; omitted fields take the paper
    defaults. ``segment_times`` defaults to ``limits["segment_time"]`` for every
    segment and ``start_times`` to their running sum from 0. Set ``goal`` (or
    the scenario's) to ``None`` and ``check_goal=False`` to skip the arrival
    check. The clearance is the distance to the obstacle's centre minus its
    radius (negative = penetration); reported clearances and curvatures are
    the worse of the exact value and the dense samples'. ``check_speeds`` also
    bounds every segment's instantaneous speed to ``[min_length, max_length] /
    segment_time`` (the planner's ``instantaneous_speed_limits``); ``sensed``
    ``(centre, radius)`` requires the whole path to stay inside that disk.
    """
    tol = tolerances or Tolerances()
    sc = dict(scenario or {})
    lim = dict(DEFAULT_LIMITS)
    lim.update(sc.get("limits") or {})
    lim.update(limits or {})
    start = sc.get("start") if start is None else start
    goal = sc.get("goal") if goal is None else goal
    if start_velocity is None:
        start_velocity = sc.get("start_velocity")
    if static_obstacles is None:
        static_obstacles = sc.get("static_obstacles", [])
    if dynamic_obstacles is None:
        dynamic_obstacles = sc.get("dynamic_obstacles", [])

    cp = _as_control_points(control_points)
    n = len(cp)
    if n == 0:
        raise ValueError("empty path")
    if segment_times is None:
        durations = np.full(n, float(lim["segment_time"]))
    else:
        durations = np.broadcast_to(np.asarray(segment_times, float), (n,)).copy()
    if start_times is None:
        starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    else:
        starts = np.asarray(start_times, dtype=float).reshape(n)
    violations: list[str] = []

    # --- clearance -------------------------------------------------------
    ts = np.linspace(0.0, 1.0, max(int(samples_per_segment), 2))
    pts = bezier_eval(cp, ts)  # (n, S, 2)
    seg_min = np.full(n, np.inf)
    dense_min = np.inf

    sc_c, sc_r = _parse_obstacles(static_obstacles, moving=False)
    min_static = np.inf
    worst_static = None
    if len(sc_r):
        dist = np.linalg.norm(pts[:, :, None, :] - sc_c[None, None], axis=-1)
        clear_dense = dist - sc_r  # (n, S, K)
        dense_min = min(dense_min, float(clear_dense.min()))
        pair_dense = clear_dense.min(axis=1)  # (n, K)
        rel = cp[:, None, :, :] - sc_c[None, :, None, :]  # (n, K, 3, 2)
        dmin, tmin = _min_norm_bezier(rel.reshape(-1, 3, 2))
        exact = dmin.reshape(n, -1) - sc_r
        clear = np.minimum(exact, pair_dense)
        i, j = np.unravel_index(np.argmin(clear), clear.shape)
        min_static = float(clear[i, j])
        worst_static = {
            "segment": int(i),
            "obstacle": int(j),
            "t": float(tmin.reshape(n, -1)[i, j]),
            "clearance": min_static,
        }
        seg_min = np.minimum(seg_min, clear.min(axis=1))
        bad = np.argwhere(clear < tol.clearance)
        for i, j in bad[:50]:
            violations.append(
                f"segment {i} enters static obstacle {j} by {-clear[i, j]:.3e} m "
                f"(t={tmin.reshape(n, -1)[i, j]:.4f})"
            )
        if len(bad) > 50:
            violations.append(f"... {len(bad) - 50} more static collisions")

    dy_c, dy_r, dy_v = _parse_obstacles(dynamic_obstacles, moving=True)
    min_dynamic = np.inf
    worst_dynamic = None
    if len(dy_r):
        times = starts[:, None] + ts[None, :] * durations[:, None]  # (n, S)
        cen = dy_c[None, None] + dy_v[None, None] * times[:, :, None, None]
        dist = np.linalg.norm(pts[:, :, None, :] - cen, axis=-1)
        clear_dense = dist - dy_r
        dense_min = min(dense_min, float(clear_dense.min()))
        pair_dense = clear_dense.min(axis=1)
        exact = np.empty((n, len(dy_r)))
        texact = np.empty((n, len(dy_r)))
        for j in range(len(dy_r)):
            dmin, tmin = closest_approach_moving(cp, starts, durations, dy_c[j], dy_v[j])
            exact[:, j] = dmin - dy_r[j]
            texact[:, j] = tmin
        clear = np.minimum(exact, pair_dense)
        i, j = np.unravel_index(np.argmin(clear), clear.shape)
        min_dynamic = float(clear[i, j])
        worst_dynamic = {
            "segment": int(i),
            "obstacle": int(j),
            "t": float(texact[i, j]),
            "time": float(starts[i] + texact[i, j] * durations[i]),
            "clearance": min_dynamic,
        }
        seg_min = np.minimum(seg_min, clear.min(axis=1))
        bad = np.argwhere(clear < tol.clearance)
        for i, j in bad[:50]:
            violations.append(
                f"segment {i} enters dynamic obstacle {j} by {-clear[i, j]:.3e} m "
                f"at mission time {starts[i] + texact[i, j] * durations[i]:.4f} s"
            )
        if len(bad) > 50:
            violations.append(f"... {len(bad) - 50} more dynamic collisions")

    # --- curvature -------------------------------------------------------
    r_turn = float(lim["min_turn_radius"])
    k_limit = 1.0 / r_turn if r_turn > 0 else np.inf
    k_dense = curvature(cp, ts)
    k_exact, k_t = max_curvature_exact(cp)
    k_seg = np.maximum(k_exact, k_dense.max(axis=1))
    for i in np.nonzero(k_seg > (1.0 + tol.curvature_rel) * k_limit)[0]:
        rad = 1.0 / k_seg[i] if k_seg[i] > 0 else np.inf
        violations.append(f"segment {i} turn radius {rad:.6g} m < {r_turn:g} m (t={k_t[i]:.4f})")
    k_max = float(k_seg.max())

    # --- lengths ---------------------------------------------------------
    lengths = arc_length(cp)
    lo, hi = float(lim["min_length"]), float(lim["max_length"])
    for i, ell in enumerate(lengths):
        if ell < lo - tol.length or ell > hi + tol.length:
            violations.append(f"segment {i} arc length {ell:.9g} m outside [{lo:g}, {hi:g}]")

    # --- continuity ------------------------------------------------------
    if n > 1:
        c0 = np.linalg.norm(cp[1:, 0] - cp[:-1, 2], axis=1)
        c1 = np.linalg.norm((cp[:-1, 2] - cp[:-1, 1]) - (cp[1:, 1] - cp[1:, 0]), axis=1)
        gaps = np.abs(starts[1:] - (starts[:-1] + durations[:-1]))
        for i in np.nonzero(c0 > tol.continuity)[0]:
            violations.append(f"C0 break {c0[i]:.3e} m between segments {i}, {i + 1}")
        for i in np.nonzero(c1 > tol.continuity)[0]:
            violations.append(f"C1 break {c1[i]:.3e} m between segments {i}, {i + 1}")
        for i in np.nonzero(gaps > tol.time)[0]:
            violations.append(f"time gap {gaps[i]:.3e} s between segments {i}, {i + 1}")
        max_c0, max_c1, max_gap = float(c0.max()), float(c1.max()), float(gaps.max())
    else:
        max_c0 = max_c1 = max_gap = 0.0

    # --- start, start velocity, start time, goal -------------------------
    start_err = 0.0
    if start is not None:
        start_err = float(np.linalg.norm(cp[0, 0] - np.asarray(start, float)))
        if start_err > tol.start:
            violations.append(f"path starts {start_err:.3e} m from the start")
    sv_err = None
    if start_velocity is not None:
        v0 = 2.0 * (cp[0, 1] - cp[0, 0]) / durations[0]
        sv_err = float(np.linalg.norm(v0 - np.asarray(start_velocity, float)))
        if sv_err > tol.start_velocity:
            violations.append(f"start velocity off by {sv_err:.3e} m/s")
    if check_start_time and abs(starts[0]) > tol.time:
        violations.append(f"first segment starts at time {starts[0]:.6g} s, not 0")
    arrival = float("nan")
    if goal is not None:
        arrival = float(np.linalg.norm(cp[-1, 2] - np.asarray(goal, float)))
        if check_goal and arrival > tol.goal:
            violations.append(f"path ends {arrival:.6g} m from the goal")
    elif check_goal:
        violations.append("no goal given to check arrival against")

    # --- instantaneous speed, exact and dense ------------------------------
    speeds = np.linalg.norm(_bezier_derivative(cp, ts), axis=-1) / durations[:, None]
    slowest, fastest = speed_range_exact(cp, durations)
    slowest = np.minimum(slowest, speeds.min(axis=1))
    fastest = np.maximum(fastest, speeds.max(axis=1))
    if check_speeds:
        v_lo = lo / durations
        v_hi = hi / durations
        for i in np.nonzero(slowest < (1.0 - tol.speed_rel) * v_lo)[0]:
            violations.append(f"segment {i} slows to {slowest[i]:.9g} m/s < {v_lo[i]:g} m/s")
        for i in np.nonzero(fastest > (1.0 + tol.speed_rel) * v_hi)[0]:
            violations.append(f"segment {i} speeds up to {fastest[i]:.9g} m/s > {v_hi[i]:g} m/s")

    # --- inside the sensed disk ------------------------------------------------
    farthest = None
    if sensed is not None:
        centre, radius = np.asarray(sensed[0], dtype=float), float(sensed[1])
        reach, t_far = farthest_from(cp, centre)
        dense_reach = np.linalg.norm(pts - centre, axis=-1).max(axis=1)
        reach = np.maximum(reach, dense_reach)
        farthest = float(reach.max())
        for i in np.nonzero(reach > radius + tol.sensed)[0]:
            violations.append(
                f"segment {i} leaves the sensed disk by {reach[i] - radius:.3e} m (t={t_far[i]:.4f})"
            )

    min_clear = float(min(min_static, min_dynamic))
    return VerificationReport(
        n_segments=n,
        min_clearance=min_clear,
        min_clearance_static=float(min_static),
        min_clearance_dynamic=float(min_dynamic),
        min_clearance_dense=float(dense_min),
        worst_static=worst_static,
        worst_dynamic=worst_dynamic,
        segment_min_clearance=seg_min.tolist(),
        max_curvature=k_max,
        max_curvature_dense=float(k_dense.max()),
        curvature_limit=float(k_limit),
        min_turn_radius_achieved=float(1.0 / k_max) if k_max > 0 else float("inf"),
        segment_lengths=lengths.tolist(),
        length_limits=(lo, hi),
        max_c0_mismatch=max_c0,
        max_c1_mismatch=max_c1,
        start_error=start_err,
        start_velocity_error=sv_err,
        arrival_error=arrival,
        max_time_gap=max_gap,
        start_time=float(starts[0]),
        end_time=float(starts[-1] + durations[-1]),
        min_speed=float(slowest.min()),
        max_speed=float(fastest.max()),
        violations=violations,
        farthest_from_sensed_centre=farthest,
    )


def mission_arrays(result: Mapping[str, Any]) -> tuple[np.ndarray, ...]:
    """``(control_points, start_times, segment_times)`` of a mission result dict."""
    segs = list(result["segments"])
    cp = np.array([s["control_points"] for s in segs], dtype=float).reshape(-1, 3, 2)
    st = np.array([s["start_time"] for s in segs], dtype=float)
    et = np.array([s["end_time"] for s in segs], dtype=float)
    return cp, st, et - st


def verify_mission(
    result: Mapping[str, Any], scenario: Mapping[str, Any], **kwargs: Any
) -> VerificationReport:
    """Verify a service/module result dict (``segments`` of ``control_points``,
    ``start_time``, ``end_time``) against its scenario; kwargs go to
    :func:`verify_path`."""
    cp, st, dur = mission_arrays(result)
    return verify_path(cp, st, scenario, segment_times=dur, **kwargs)
