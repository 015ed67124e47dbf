"""The paper's method, re-implemented with scipy's SLSQP (benchmark baseline).

Faithful to Sec. II of the paper:

* each window plans ``m = segments_per_window`` quadratic Bezier segments; the
  design variables are ``P1`` and ``P2`` of every segment (``4 m`` numbers),
  ``P0`` of the first is the current position and ``P0`` of the others is the
  previous ``P2``;
* equality constraints: C1 between consecutive segments (eq. 11), including
  between the last committed segment and the first planned one;
* inequality constraints: clearance ``|B(t) - c_j(time)| - r_j >= 0`` (eq. 8)
  at ``t = 0, 0.05, ..., 1`` (21 samples) of every segment, for the obstacles
  whose edge is within ``m * max_length`` of the current position at the start
  of the window (dynamic obstacles are predicted along their known trajectory
  at each sample's mission time); arc length in ``[min_length, max_length]``
  (eq. 9) by Gauss-Legendre integration; turn radius (eq. 10) at the same 21
  samples;
* objectives eqs. 3-7 (length, time, energy);
* SLSQP with analytic gradients from three starts (Sec. II.E.2): the previous
  window's segments 2..m plus a straight ``0.75 max_length`` segment toward the
  goal, and the two eq.-12 curves toward +x and +y; the best feasible result is
  kept, its first segment is flown, and the window recedes.

Choices the paper leaves open, documented here:

* The t = 0 samples of the first segment are the fixed current position; they
  are constants and are left out.
* Eq. 10 is imposed at the samples as ``(2 |w|^3 / r_turn)^2 - (a x b)^2 >= 0``
  (curvature ``|a x b| / (2 |w|^3) <= 1 / r_turn``, squared to be smooth), scaled
  to order one.
* Eq. 12 as printed, ``y = y0 + (i - 2 i^2) / m * max_length``, heads for -y and
  leaves the field; we read it as ``y = y0 + (i - i^2 / (2 m)) * max_length``,
  which matches the text: it starts out toward the goal (about 40 degrees for
  m = 3) and curves to +x. The +y guess swaps x and y. In the first window,
  which has no previous plan, the first start is ``m`` straight segments of
  ``0.75 max_length`` toward the goal.
* ``extra_starts`` (default 0, faithful) adds starts fanned around the current
  heading; the findings show three starts often all fail.
* Stop rule. The paper stops near the goal. Here, once the goal is within
  ``m * max_length``, each window first tries to *end at the goal*: ``k``
  segments (smallest feasible ``k`` from ``ceil(d / max_length)`` to ``m``) with
  the equality ``P2_k = goal``. If that is feasible the whole plan is
  committed and the mission ends with status ``"arrived"``. Otherwise a normal
  window is flown. With ``terminal=False`` the mission stops with status
  ``"near_goal"`` once the goal is within ``max_length``. A window with no
  feasible start ends the mission with ``"no_feasible_start"``; the window
  budget ends it with ``"budget"``. ``final_distance`` is always reported.
* Feasibility of a start's result is judged on the problem's own constraints
  (21 samples) with tolerance ``feas_tol``, as the paper's removal of
  infeasible segments does; it is *not* a dense check (use
  :mod:`bench.verifier` for that).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import minimize

from bench.verifier import Aircraft, optimal_energy_per_metre

__all__ = ["BaselineConfig", "plan_mission", "solve_window"]

DEFAULT_LIMITS = {
    "segment_time": 1.0,
    "min_length": 10.0,
    "max_length": 15.0,
    "min_turn_radius": 5.0,
}


@dataclass
class BaselineConfig:
    """Knobs of the baseline; the defaults follow the paper."""

    samples: int = 21  # t = 0, 0.05, ..., 1
    gauss_nodes: int = 16  # Gauss-Legendre nodes for lengths and energy
    maxiter: int = 500
    ftol: float = 1e-6  # like fmincon's default tolerances
    feas_tol: float = 1e-6
    extra_starts: int = 0
    fan_angle: float = math.radians(20.0)  # spacing of the extra starts
    terminal: bool = True
    max_windows: int = 80
    aircraft: Aircraft = field(default_factory=Aircraft)


# ---------------------------------------------------------------------------
# One window
# ---------------------------------------------------------------------------


class _Window:
    """The optimisation problem of one receding-horizon window."""

    def __init__(
        self,
        p0: np.ndarray,
        v_in: np.ndarray | None,
        t0: float,
        m: int,
        goal: np.ndarray,
        static: tuple[np.ndarray, np.ndarray],
        dynamic: tuple[np.ndarray, np.ndarray, np.ndarray],
        limits: Mapping[str, float],
        objective: str,
        cfg: BaselineConfig,
        terminal: bool,
    ) -> None:
        self.p0 = np.asarray(p0, float)
        self.v_in = None if v_in is None else np.asarray(v_in, float)
        self.t0 = float(t0)
        self.m = m
        self.goal = np.asarray(goal, float)
        self.T = float(limits["segment_time"])
        self.lmin = float(limits["min_length"])
        self.lmax = float(limits["max_length"])
        self.rturn = float(limits["min_turn_radius"])
        self.objective = objective
        self.cfg = cfg
        self.terminal = terminal
        self.ac = cfg.aircraft
        self.de_opt = optimal_energy_per_metre(self.ac)[0]
        self.vmax = self.lmax / self.T

        # Field of view: obstacle edge within m * max_length of p0 at t0.
        fov = m * self.lmax
        sc, sr = static
        keep = np.linalg.norm(sc - self.p0, axis=1) - sr <= fov
        self.sc, self.sr = sc[keep], sr[keep]
        dc, dr, dv = dynamic
        keep = np.linalg.norm(dc + dv * self.t0 - self.p0, axis=1) - dr <= fov
        self.dc, self.dr, self.dv = dc[keep], dr[keep], dv[keep]

        n = 2 * m  # rows of X: P1_0, P2_0, P1_1, P2_1, ...
        ts = np.linspace(0.0, 1.0, cfg.samples)
        self.ts = ts
        # Linear maps: per segment, P0/P1/P2 as combinations of X rows (+ p0).
        sel = np.zeros((m, 3, n))
        off = np.zeros((m, 3))  # coefficient of p0
        for i in range(m):
            if i == 0:
                off[i, 0] = 1.0
            else:
                sel[i, 0, 2 * i - 1] = 1.0
            sel[i, 1, 2 * i] = 1.0
            sel[i, 2, 2 * i + 1] = 1.0
        self.sel, self.off = sel, off

        def rows(basis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            # basis (K, 3): Bernstein-type weights of P0, P1, P2 at K params.
            a = np.einsum("kq,iqn->ikn", basis, sel).reshape(-1, n)
            o = np.einsum("kq,iq->ik", basis, off).reshape(-1)
            return a, o

        bern = np.stack([(1 - ts) ** 2, 2 * (1 - ts) * ts, ts**2], axis=1)
        dbern = np.stack([-2 * (1 - ts), 2 * (1 - 2 * ts), 2 * ts], axis=1)
        self.A_pos, self.o_pos = rows(bern)  # (m*S, n)
        self.A_der, self.o_der = rows(dbern)
        seg_of_row = np.repeat(np.arange(m), len(ts))
        t_of_row = np.tile(ts, m)
        # Drop the constant t = 0 sample of the first segment.
        self.clear_rows = np.arange(1, m * len(ts))
        self.sample_time = self.t0 + (seg_of_row + t_of_row) * self.T
        self.t_of_row = t_of_row
        self.seg_of_row = seg_of_row

        gx, gw = np.polynomial.legendre.leggauss(cfg.gauss_nodes)
        gx = 0.5 * (gx + 1.0)
        self.gw = 0.5 * gw
        gdb = np.stack([-2 * (1 - gx), 2 * (1 - 2 * gx), 2 * gx], axis=1)
        self.A_gd, self.o_gd = rows(gdb)  # (m*G, n)
        self.G = len(gx)
        # a = P1 - P0, b = P2 - P1 per segment.
        self.A_a, self.o_a = rows(np.array([[-1.0, 1.0, 0.0]]))
        self.A_b, self.o_b = rows(np.array([[0.0, -1.0, 1.0]]))
        self.curv_scale = 4.0 * (0.5 * self.lmin) ** 6 / self.rturn**2

        # Equalities as E x = e on the flattened x (X row-major, 2 per row).
        eq_rows = []
        eq_rhs = []

        def eq_point(coefs: dict[int, float], rhs: np.ndarray) -> None:
            for d in range(2):
                row = np.zeros(2 * n)
                for k, c in coefs.items():
                    row[2 * k + d] = c
                eq_rows.append(row)
                eq_rhs.append(rhs[d])

        if self.v_in is not None:  # P1_0 - p0 = v_in
            eq_point({0: 1.0}, self.p0 + self.v_in)
        for i in range(m - 1):  # 2 P2_i - P1_i - P1_{i+1} = 0
            eq_point({2 * i + 1: 2.0, 2 * i: -1.0, 2 * i + 2: -1.0}, np.zeros(2))
        if terminal:
            eq_point({2 * m - 1: 1.0}, self.goal)
        self.E = np.array(eq_rows).reshape(-1, 2 * n)
        self.e = np.array(eq_rhs)

    # -- helpers ---------------------------------------------------------
    def control_points(self, x: np.ndarray) -> np.ndarray:
        X = x.reshape(-1, 2)
        cp = np.einsum("iqn,nd->iqd", self.sel, X) + self.off[..., None] * self.p0
        return cp

    def _lin(self, A: np.ndarray, o: np.ndarray, x: np.ndarray) -> np.ndarray:
        return A @ x.reshape(-1, 2) + o[:, None] * self.p0

    @staticmethod
    def _jac(A: np.ndarray, vec: np.ndarray) -> np.ndarray:
        # d(f_r)/dX[k, d] = A[r, k] * vec[r, d]  -> (R, 2n)
        return (A[:, :, None] * vec[:, None, :]).reshape(len(A), -1)

    def _g_over_eta(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kp, ki = self.ac.k_p, self.ac.k_i
        D = kp * v**2 + ki / v**2
        dD = 2 * kp * v - 2 * ki / v**3
        mid = -0.0024 * v**3 + 0.084 * v**2 - 0.9 * v + 3.6
        dmid = -0.0072 * v**2 + 0.168 * v - 0.9
        eta = np.where(v <= 10.0, 0.06 * v, np.where(v < 20.0, mid, 1e-5))
        deta = np.where(v <= 10.0, 0.06, np.where(v < 20.0, dmid, 0.0))
        return D / eta, (dD * eta - D * deta) / eta**2

    # -- objective ---------------------------------------------------------
    def objective_fun(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        D = self._lin(self.A_gd, self.o_gd, x)  # (m*G, 2)
        sp = np.linalg.norm(D, axis=1) + 1e-300
        w = np.tile(self.gw, self.m)
        tail = self.control_points(x)[-1, 2] - self.goal
        lf = math.hypot(tail[0], tail[1])
        dlf = np.zeros(4 * self.m)
        if lf > 1e-12:
            dlf[-2:] = tail / lf
        if self.objective == "length":
            coef = w
            val = float(np.sum(w * sp)) + lf
            tail_w = 1.0
        elif self.objective == "time":
            coef = np.zeros_like(w)
            val = self.m * self.T + lf / self.vmax
            tail_w = 1.0 / self.vmax
        elif self.objective == "energy":
            g, dg = self._g_over_eta(sp / self.T)
            val = float(np.sum(w * g * sp)) + lf * self.de_opt
            coef = w * (dg * sp / self.T + g)
            tail_w = self.de_opt
        else:
            raise ValueError(f"unknown objective {self.objective!r}")
        grad = self._jac(self.A_gd, coef[:, None] * D / sp[:, None]).sum(axis=0)
        return val, grad + tail_w * dlf

    # -- constraints ---------------------------------------------------------
    def ineq(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vals = []
        jacs = []
        P = self._lin(self.A_pos, self.o_pos, x)[self.clear_rows]  # (R, 2)
        A = self.A_pos[self.clear_rows]
        if len(self.sr):
            diff = P[:, None, :] - self.sc[None]  # (R, K, 2)
            dist = np.linalg.norm(diff, axis=-1)
            u = diff / np.maximum(dist, 1e-12)[..., None]
            vals.append((dist - self.sr).reshape(-1))
            jacs.append((A[:, None, :, None] * u[:, :, None, :]).reshape(dist.size, -1))
        if len(self.dr):
            tt = self.sample_time[self.clear_rows]
            cen = self.dc[None] + self.dv[None] * tt[:, None, None]
            diff = P[:, None, :] - cen
            dist = np.linalg.norm(diff, axis=-1)
            u = diff / np.maximum(dist, 1e-12)[..., None]
            vals.append((dist - self.dr).reshape(-1))
            jacs.append((A[:, None, :, None] * u[:, :, None, :]).reshape(dist.size, -1))
        # Segment lengths by Gauss-Legendre.
        D = self._lin(self.A_gd, self.o_gd, x)
        sp = np.linalg.norm(D, axis=1) + 1e-300
        wsp = (np.tile(self.gw, self.m) * sp).reshape(self.m, self.G)
        ell = wsp.sum(axis=1)
        dl = self._jac(self.A_gd, (np.tile(self.gw, self.m) / sp)[:, None] * D)
        dl = dl.reshape(self.m, self.G, -1).sum(axis=1)
        vals += [ell - self.lmin, self.lmax - ell]
        jacs += [dl, -dl]
        # Turn radius at the samples.
        a = self._lin(self.A_a, self.o_a, x)  # (m, 2)
        b = self._lin(self.A_b, self.o_b, x)
        t = self.t_of_row[:, None]
        ar, br = a[self.seg_of_row], b[self.seg_of_row]
        wv = (1 - t) * ar + t * br
        w2 = np.einsum("ij,ij->i", wv, wv)
        cr = ar[:, 0] * br[:, 1] - ar[:, 1] * br[:, 0]
        r2 = self.rturn**2
        h = (4.0 * w2**3 / r2 - cr**2) / self.curv_scale
        dw = (24.0 / r2) * (w2**2)[:, None] * wv
        dcr_da = np.stack([br[:, 1], -br[:, 0]], axis=1)
        dcr_db = np.stack([-ar[:, 1], ar[:, 0]], axis=1)
        dh_da = (dw * (1 - t) - 2 * cr[:, None] * dcr_da) / self.curv_scale
        dh_db = (dw * t - 2 * cr[:, None] * dcr_db) / self.curv_scale
        Aa, Ab = self.A_a[self.seg_of_row], self.A_b[self.seg_of_row]
        vals.append(h)
        jacs.append(self._jac(Aa, dh_da) + self._jac(Ab, dh_db))
        return np.concatenate(vals), np.vstack(jacs)

    def eq(self, x: np.ndarray) -> np.ndarray:
        return self.E @ x - self.e

    def max_violation(self, x: np.ndarray) -> float:
        g, _ = self.ineq(x)
        viol = float(max(0.0, -g.min())) if len(g) else 0.0
        if len(self.e):
            viol = max(viol, float(np.abs(self.eq(x)).max()))
        return viol

    # -- solve -------------------------------------------------------------
    def solve(self, x0: np.ndarray) -> dict[str, Any]:
        cache: dict[str, Any] = {"x": None}

        def ineq_cached(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            if cache["x"] is None or not np.array_equal(cache["x"], x):
                cache["x"] = np.array(x, copy=True)
                cache["val"] = self.ineq(x)
            return cache["val"]

        cons = [
            {
                "type": "ineq",
                "fun": lambda x: ineq_cached(x)[0],
                "jac": lambda x: ineq_cached(x)[1],
            }
        ]
        if len(self.e):
            cons.append({"type": "eq", "fun": self.eq, "jac": lambda x: self.E})
        res = minimize(
            self.objective_fun,
            x0,
            jac=True,
            method="SLSQP",
            constraints=cons,
            options={"maxiter": self.cfg.maxiter, "ftol": self.cfg.ftol},
        )
        viol = self.max_violation(res.x)
        return {
            "x": res.x,
            "objective": float(self.objective_fun(res.x)[0]),
            "violation": viol,
            "feasible": bool(viol <= self.cfg.feas_tol and np.all(np.isfinite(res.x))),
            "nit": int(getattr(res, "nit", 0)),
            "message": str(res.message),
        }


def _straight(p0: np.ndarray, ends: list[np.ndarray]) -> np.ndarray:
    """Flattened X for straight segments through the given end points."""
    rows = []
    prev = p0
    for e in ends:
        rows += [0.5 * (prev + e), e]
        prev = e
    return np.array(rows).reshape(-1)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.array([1.0, 0.0])


def _normal_starts(
    p0: np.ndarray,
    heading: np.ndarray | None,
    goal: np.ndarray,
    prev_cp: np.ndarray | None,
    m: int,
    lmax: float,
    cfg: BaselineConfig,
) -> list[tuple[str, np.ndarray]]:
    to_goal = _unit(goal - p0)
    starts = []
    if prev_cp is not None and len(prev_cp) >= 2:
        keep = prev_cp[1:]  # segments 2..m of the previous plan
        last = keep[-1, 2]
        extra = last + 0.75 * lmax * _unit(goal - last)
        rows = []
        for seg in keep:
            rows += [seg[1], seg[2]]
        rows += [0.5 * (last + extra), extra]
        starts.append(("previous", np.array(rows[: 4 * m]).reshape(-1)))
    else:
        ends = [p0 + 0.75 * lmax * (i + 1) * to_goal for i in range(m)]
        starts.append(("toward_goal", _straight(p0, ends)))
    # Eq. 12 (as read, see module docstring): curve toward +x, and toward +y.
    for name, swap in (("curve_x", False), ("curve_y", True)):
        ends = []
        for i in range(1, m + 1):
            dx, dy = i * lmax, (i - i * i / (2.0 * m)) * lmax
            ends.append(p0 + (np.array([dy, dx]) if swap else np.array([dx, dy])))
        starts.append((name, _straight(p0, ends)))
    if cfg.extra_starts:
        h = _unit(heading) if heading is not None else to_goal
        base = math.atan2(h[1], h[0])
        for k in range(cfg.extra_starts):
            j = (k // 2 + 1) * (1 if k % 2 == 0 else -1)
            ang = base + j * cfg.fan_angle
            d = np.array([math.cos(ang), math.sin(ang)])
            ends = [p0 + 0.75 * lmax * (i + 1) * d for i in range(m)]
            starts.append((f"fan{j:+d}", _straight(p0, ends)))
    return starts


def _terminal_starts(
    p0: np.ndarray, goal: np.ndarray, prev_cp: np.ndarray | None, k: int
) -> list[tuple[str, np.ndarray]]:
    chord = goal - p0
    normal = np.array([-chord[1], chord[0]])
    starts = [("straight", _straight(p0, [p0 + chord * (i + 1) / k for i in range(k)]))]
    for sgn in (1.0, -1.0):
        ends = []
        for i in range(k):
            s = (i + 1) / k
            ends.append(p0 + chord * s + sgn * 0.3 * math.sin(math.pi * s) * normal)
        starts.append((f"bulge{'+' if sgn > 0 else '-'}", _straight(p0, ends)))
    if prev_cp is not None and len(prev_cp) > k:
        rows = []
        for seg in prev_cp[1 : k + 1]:
            rows += [seg[1], seg[2]]
        rows[-1] = goal
        starts.append(("previous", np.array(rows).reshape(-1)))
    return starts


def solve_window(window: _Window, starts: list[tuple[str, np.ndarray]]) -> dict[str, Any]:
    """Run SLSQP from each start; return the best feasible result (or None)."""
    best = None
    n_feasible = 0
    nit = 0
    for name, x0 in starts:
        out = window.solve(x0)
        nit += out["nit"]
        if out["feasible"]:
            n_feasible += 1
            if best is None or out["objective"] < best["objective"]:
                best = dict(out, start=name)
    return {"best": best, "n_feasible": n_feasible, "n_starts": len(starts), "nit": nit}


# ---------------------------------------------------------------------------
# Mission
# ---------------------------------------------------------------------------


def _obstacles(scenario: Mapping[str, Any]):
    st = scenario.get("static_obstacles", []) or []
    dy = scenario.get("dynamic_obstacles", []) or []
    sc = np.array([o["center"] for o in st], float).reshape(-1, 2)
    sr = np.array([o["radius"] for o in st], float).reshape(-1)
    dc = np.array([o["center"] for o in dy], float).reshape(-1, 2)
    dr = np.array([o["radius"] for o in dy], float).reshape(-1)
    dv = np.array([o.get("velocity", (0, 0)) for o in dy], float).reshape(-1, 2)
    return (sc, sr), (dc, dr, dv)


def plan_mission(scenario: Mapping[str, Any], config: BaselineConfig | None = None) -> dict[str, Any]:
    """Fly a whole mission with the paper's method.

    Returns a dict with ``segments`` (list of ``control_points`` [[x, y] x 3],
    ``start_time``, ``end_time``), ``status`` (``arrived`` | ``near_goal`` |
    ``no_feasible_start`` | ``budget``), ``arrived``, ``final_distance``,
    ``windows`` (per window: ``index``, ``start_time``, ``kind``,
    ``wall_time_s``, ``success``, ``n_starts``, ``n_feasible``, ``best_start``,
    ``objective``, ``nit``) and ``total_wall_time_s``.
    """
    cfg = config or BaselineConfig()
    lim = dict(DEFAULT_LIMITS)
    lim.update(scenario.get("limits") or {})
    m = int(scenario.get("segments_per_window", 3))
    objective = scenario.get("objective", "length")
    start = np.asarray(scenario.get("start", (0.0, 0.0)), float)
    goal = np.asarray(scenario.get("goal", (100.0, 100.0)), float)
    static, dynamic = _obstacles(scenario)
    T = float(lim["segment_time"])
    lmax = float(lim["max_length"])
    sv = scenario.get("start_velocity")
    v_in = None if sv is None else 0.5 * T * np.asarray(sv, float)

    pos = start.copy()
    t0 = 0.0
    prev_cp: np.ndarray | None = None
    committed: list[np.ndarray] = []
    windows: list[dict[str, Any]] = []
    status = "budget"
    t_mission = time.perf_counter()

    def record(kind: str, wall: float, out: dict[str, Any]) -> None:
        best = out["best"]
        windows.append(
            {
                "index": len(windows),
                "start_time": t0,
                "kind": kind,
                "wall_time_s": wall,
                "success": best is not None,
                "n_starts": out["n_starts"],
                "n_feasible": out["n_feasible"],
                "best_start": None if best is None else best["start"],
                "objective": None if best is None else best["objective"],
                "nit": out["nit"],
            }
        )

    for _ in range(cfg.max_windows):
        dist = float(np.linalg.norm(goal - pos))
        if not cfg.terminal and dist <= lmax:
            status = "near_goal"
            break
        if cfg.terminal and dist <= m * lmax:
            done = False
            for k in range(max(1, math.ceil(dist / lmax)), m + 1):
                tic = time.perf_counter()
                win = _Window(pos, v_in, t0, k, goal, static, dynamic, lim, objective, cfg, True)
                out = solve_window(win, _terminal_starts(pos, goal, prev_cp, k))
                record(f"terminal{k}", time.perf_counter() - tic, out)
                if out["best"] is not None:
                    cps = win.control_points(out["best"]["x"])
                    committed.extend(cps)
                    pos = cps[-1, 2].copy()
                    t0 += k * T
                    done = True
                    break
            if done:
                status = "arrived"
                break
        tic = time.perf_counter()
        win = _Window(pos, v_in, t0, m, goal, static, dynamic, lim, objective, cfg, False)
        heading = None if v_in is None else v_in
        starts = _normal_starts(pos, heading, goal, prev_cp, m, lmax, cfg)
        out = solve_window(win, starts)
        record("normal", time.perf_counter() - tic, out)
        if out["best"] is None:
            status = "no_feasible_start"
            break
        cps = win.control_points(out["best"]["x"])
        committed.append(cps[0])
        prev_cp = cps
        pos = cps[0, 2].copy()
        v_in = cps[0, 2] - cps[0, 1]
        t0 += T

    segments = [
        {
            "control_points": seg.tolist(),
            "start_time": i * T,
            "end_time": (i + 1) * T,
        }
        for i, seg in enumerate(committed)
    ]
    return {
        "segments": segments,
        "status": status,
        "arrived": status == "arrived",
        "final_distance": float(np.linalg.norm(goal - pos)),
        "windows": windows,
        "total_wall_time_s": time.perf_counter() - t_mission,
    }
