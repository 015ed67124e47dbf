"""A mission as a figure (matplotlib, the optional ``viz`` extra): the viewer's picture, for reports.

:func:`plot_mission` draws the scenario's static obstacles, the moving obstacles
at a few instants (time-lapse, with matching time marks on the path), the
committed path coloured by speed from blue at V_min to yellow at V_max
(viridis), an optional full-knowledge path, start and goal, with axes in metres.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

V_TOL = 1e-9


def _bezier(cp: list[list[float]], u: float) -> tuple[float, float]:
    a, b, c = (1 - u) ** 2, 2 * u * (1 - u), u * u
    return (
        a * cp[0][0] + b * cp[1][0] + c * cp[2][0],
        a * cp[0][1] + b * cp[1][1] + c * cp[2][1],
    )


def _curve(seg: dict[str, Any], n: int = 24) -> list[tuple[float, float]]:
    return [_bezier(seg["control_points"], k / n) for k in range(n + 1)]


def _position(segments: list[dict[str, Any]], t: float) -> tuple[float, float] | None:
    for s in segments:
        t0, t1 = float(s["start_time"]), float(s["end_time"])
        if t0 - V_TOL <= t <= t1 + V_TOL:
            u = min(1.0, max(0.0, (t - t0) / max(t1 - t0, 1e-12)))
            return _bezier(s["control_points"], u)
    return None


def _lapse_times(t_end: float, dt: float) -> list[float]:
    every = max(dt, math.ceil(t_end / 4 / dt) * dt)
    out, t = [], 0.0
    while t <= t_end + V_TOL:
        out.append(t)
        t += every
    return out


def plot_mission(
    result: dict[str, Any],
    scenario: dict[str, Any],
    path: str | Path,
    *,
    full_knowledge: dict[str, Any] | None = None,
    title: str | None = None,
    dpi: int = 200,
) -> Path:
    """Draw ``result`` (a mission document, ``MissionResult.to_dict()``) over ``scenario``; save to ``path``.

    The format follows the file name (``.png``, ``.pdf``, ``.svg``). ``full_knowledge``
    (another mission document) is overlaid dashed. Returns the path written.
    """
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.patches import Circle

    limits = scenario.get("limits") or {}
    dt = float(limits.get("segment_time", 1.0))
    vmin = float(limits.get("min_length", 10.0)) / dt
    vmax = float(limits.get("max_length", 15.0)) / dt
    start = scenario.get("start", [0.0, 0.0])
    goal = scenario.get("goal", [100.0, 100.0])
    segments = list(result.get("segments") or [])
    t_end = float(segments[-1]["end_time"]) if segments else 0.0

    fig, ax = plt.subplots(figsize=(6.4, 5.6), constrained_layout=True)
    for o in scenario.get("static_obstacles", []):
        ax.add_patch(Circle(o["center"], o["radius"], fc="#9aa1ab", ec="#3f4650", lw=0.7, zorder=1))

    times = _lapse_times(t_end, dt) if segments else [0.0]
    for o in scenario.get("dynamic_obstacles", []):
        (cx, cy), (vx, vy) = o["center"], o["velocity"]
        for t in times:
            c = (cx + vx * t, cy + vy * t)
            ax.add_patch(
                Circle(c, o["radius"], fc=(0.79, 0.27, 0.24, 0.06), ec="#a3332b", lw=0.7, ls="--", zorder=2)
            )
            ax.annotate(f"{t:.0f} s", c, ha="center", va="center", fontsize=7, color="#7a231d", zorder=3)
        ax.plot([cx, cx + vx * t_end], [cy, cy + vy * t_end], ls=":", lw=0.8, color="#a3332b", zorder=2)

    # viridis from its blue (0.25) to its yellow (1.0), as in the viewer
    cmap = ListedColormap(plt.get_cmap("viridis")(np.linspace(0.25, 1.0, 256)))
    norm = Normalize(vmin, vmax)
    if full_knowledge and full_knowledge.get("segments"):
        pts = [p for s in full_knowledge["segments"] for p in _curve(s)]
        ax.plot(
            *zip(*pts, strict=True), ls=(0, (2, 2)), lw=1.4, color="#1a9850", zorder=4, label="full knowledge"
        )
    if segments:
        lines, speeds = [], []
        for s in segments:
            pts = _curve(s)
            lines.append(pts)
            t = float(s["end_time"]) - float(s["start_time"])
            speeds.append(float(s.get("speed") or float(s["length"]) / max(t, 1e-12)))
        ax.add_collection(LineCollection(lines, colors="#111418", linewidths=3.6, zorder=5, capstyle="round"))
        lc = LineCollection(lines, cmap=cmap, norm=norm, linewidths=2.4, zorder=6, capstyle="round")
        lc.set_array(speeds)
        ax.add_collection(lc)
        joints = [s["control_points"][2] for s in segments]
        ax.scatter(
            [j[0] for j in joints],
            [j[1] for j in joints],
            s=6,
            c="white",
            edgecolors="#111418",
            linewidths=0.5,
            zorder=7,
        )
        cb = fig.colorbar(lc, ax=ax, shrink=0.7, pad=0.02)
        cb.set_label("speed [m/s]")
        if scenario.get("dynamic_obstacles"):
            for t in times:
                p = _position(segments, t)
                if p:
                    ax.plot(*p, "o", ms=3.5, color="#7a1c15", mec="white", mew=0.6, zorder=8)
                    ax.annotate(
                        f"{t:.0f} s", p, xytext=(4, -9), textcoords="offset points", fontsize=7,
                        color="#7a1c15", fontweight="bold", zorder=8,
                    )  # fmt: skip
    backup = list(result.get("backup") or [])
    if backup:  # what a mission that did not arrive is left on, as the viewer draws it
        pts = [p for s in backup for p in _curve(s)]
        ax.plot(*zip(*pts, strict=True), ls=(0, (3, 3)), lw=1.4, color="#b2182b", zorder=5, label="backup")
    ax.plot(*start, "o", ms=6, color="#111418", zorder=9, label="start")
    ax.plot(*goal, "*", ms=12, color="#f2c200", mec="#111418", mew=0.8, zorder=9, label="goal")

    drawn = segments + backup
    xs = [0.0, 100.0, start[0], goal[0]] + [p[0] for s in drawn for p in s["control_points"]]
    ys = [0.0, 100.0, start[1], goal[1]] + [p[1] for s in drawn for p in s["control_points"]]
    ax.set_xlim(min(xs) - 5, max(xs) + 5)
    ax.set_ylim(min(ys) - 5, max(ys) + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="#e3e6ea", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    m = result.get("metrics") or {}
    if title is None:
        parts = [
            str(result.get("name") or scenario.get("name") or "mission"),
            str(result.get("objective", "")),
        ]
        if m.get("length") is not None:
            parts.append(f"L = {m['length']:.1f} m, T = {m['time']:.1f} s")
        parts.append(str(result.get("status", "")).replace("_", " "))
        title = " · ".join(p for p in parts if p)
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.92)
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
