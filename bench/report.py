"""Run every study and write docs/benchmarks.md, docs/benchmarks.json and docs/img/*.png."""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import uavplan
from uavplan import scenarios

from bench import studies_core as sc
from bench import study_safety

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------
# Machine and versions
# ---------------------------------------------------------------------------


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _cmd(*args: str) -> str:
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=20).stdout.strip() or "n/a"
    except (OSError, subprocess.SubprocessError):
        return "n/a"


def _version(mod: str) -> str:
    try:
        from importlib.metadata import version

        return version(mod)
    except Exception:  # noqa: BLE001 - any failure means "unknown"
        return "n/a"


def _core_built() -> str:
    try:
        from uavplan import _core

        t = os.path.getmtime(_core.__file__)
        return _dt.datetime.fromtimestamp(t, _dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    except (OSError, AttributeError, TypeError):
        return "n/a"


def machine() -> dict[str, Any]:
    return {
        "uavplan_core_built": _core_built(),
        "date_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "nproc": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "load_average_at_start": list(os.getloadavg()),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": _version("scipy"),
        "matplotlib": _version("matplotlib"),
        "ompl": _version("ompl"),
        "uavplan": _version("uavplan"),
        "rustc": _cmd("rustc", "--version"),
        "git_commit": _cmd("git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"),
    }


# ---------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


EXAMPLE = ("paper", 1, "length", "first_feasible", 3)


def _missions(
    res: dict[str, Any], kind: str, obj: str, pol: str, m: int = 3, guidance: str = sc.DEFAULT_GUIDANCE
) -> list[dict[str, Any]]:
    return [
        x
        for x in res["missions"]
        if x["set"] == kind
        and x["objective"] == obj
        and x["policy"] == pol
        and x["m"] == m
        and x.get("guidance", "paper") == guidance
        and not x["full_knowledge"]
    ]


def plot_latency(res: dict[str, Any], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    allv = [
        w
        for x in res["missions"]
        if not x["full_knowledge"] and x.get("guidance", "paper") == sc.DEFAULT_GUIDANCE
        for w in x["window_ms"]
    ]
    lo = max(min(allv, default=0.1), 0.05)
    hi = max(allv, default=1000.0)
    bins = np.logspace(math.log10(lo), math.log10(hi * 1.01), 40)
    for kind in ("paper", "dense"):
        for pol in sc.POLICIES:
            v = [w for x in _missions(res, kind, "length", pol) for w in x["window_ms"]]
            if v:
                ax.hist(v, bins=bins, histtype="step", lw=1.5, label=f"{kind}, {pol} (n={len(v)})")
    ax.set_xscale("log")
    ax.set_xlabel("per-window planning time (ms)")
    ax.set_ylabel("windows")
    ax.set_title("Per-window latency, length objective, m = 3")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_mission(res: dict[str, Any], path: Path) -> None:
    from matplotlib.collections import LineCollection

    from bench.tangent_graph import scenario_bound

    plt = _plt()
    kind, seed, obj, pol, m = EXAMPLE
    doc = sc.scenario(kind, seed, obj, pol, m)
    ex = res.get("example_mission") or {}
    fig, ax = plt.subplots(figsize=(6.2, 6))
    for o in doc["static_obstacles"]:
        ax.add_patch(plt.Circle(o["center"], o["radius"], color="0.6", alpha=0.6, lw=0))
    b = scenario_bound(doc)
    if b.found:
        ax.plot(b.polyline[:, 0], b.polyline[:, 1], "k--", lw=0.8, label=f"lower bound {b.length:.1f} m")
    s7 = res["studies"].get("ompl") or {}
    for r in s7.get("per_field", []):
        if r["seed"] == seed and r["success"] and kind == "paper":
            poly = np.asarray(r["polyline"], float)
            ax.plot(
                poly[:, 0],
                poly[:, 1],
                ":",
                color="tab:red",
                lw=1.2,
                marker=".",
                ms=4,
                label=f"OMPL {s7['config']['planner']} {r['length_m']:.1f} m",
            )
    cp = np.asarray(ex.get("control_points", []), float).reshape(-1, 3, 2)
    if len(cp):
        t = np.linspace(0, 1, 40)[:, None]
        pts, spd = [], []
        for seg in cp:
            p = (1 - t) ** 2 * seg[0] + 2 * (1 - t) * t * seg[1] + t**2 * seg[2]
            v = 2 * (1 - t) * (seg[1] - seg[0]) + 2 * t * (seg[2] - seg[1])
            pts.append(p)
            spd.append(np.linalg.norm(v, axis=1))
        p = np.vstack(pts)
        s = np.concatenate(spd)
        segs = np.stack([p[:-1], p[1:]], axis=1)
        lc = LineCollection(segs, array=0.5 * (s[:-1] + s[1:]), cmap="viridis", lw=2.5)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="speed (m/s)", shrink=0.8)
        ax.plot(cp[:, 0, 0], cp[:, 0, 1], "k.", ms=3)
    ax.plot(*doc["start"], "go", label="start")
    ax.plot(*doc["goal"], "r*", ms=12, label="goal")
    length = ex.get("length", float("nan"))
    ax.set_title(f"{kind}_random-{seed}, {obj} objective ({pol}): {length:.1f} m")
    ax.set_xlim(-5, 105)
    ax.set_ylim(-5, 105)
    ax.set_aspect("equal")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_figure7(rows: list[dict[str, Any]], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for seed in sorted({r["seed"] for r in rows}):
        rs = [r for r in rows if r["seed"] == seed and r["reached_goal"]]
        if not rs:
            continue
        xs = [r["compute_ms_total"] / 1e3 for r in rs]
        ys = [r["length_m"] for r in rs]
        ax.plot(xs, ys, "o:", lw=1, label=f"paper_random-{seed} (dotted: increasing m)")
        for r, xx, yy in zip(rs, xs, ys, strict=True):
            ax.annotate(f"m={r['m']}", (xx, yy), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("total planning time of the mission (s, sum of windows)")
    ax.set_ylabel("path length (m)")
    ax.set_title("Figure 7 analogue: segments per window m")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------


def _f(v: Any, nd: int = 2) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "–"
        if abs(v) >= 1e5:
            return f"{v:.3g}"
        return f"{v:.{nd}f}"
    return str(v)


def _table(headers: list[str], rows: list[list[Any]]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_f(c) if not isinstance(c, str) else c for c in r) + " |")
    return "\n".join(out)


def _pct(v: float | None) -> str:
    return "–" if v is None else f"{100 * v:.0f}%"


def _viol(r: dict[str, Any]) -> str:
    return f"{r['violations']}" + (" (+ short last)" if r.get("short_last_segment") else "")


def markdown(res: dict[str, Any]) -> str:
    m = res["machine"]
    cfg = res["config"]
    st = res["studies"]
    L: list[str] = []
    a = L.append
    a("# Benchmarks")
    a("")
    a(
        "Generated by `python -m bench all"
        + (" --quick" if cfg["quick"] else "")
        + "` — do not edit by hand. Every number below comes from one run of that command; "
        "ratios compare figures measured in the same run. All planning goes through the "
        "installed `uavplan` module (Rust core); every committed path is re-checked by the "
        "independent dense verifier `bench/verifier.py`."
    )
    if cfg["quick"]:
        a("")
        a("**This is a `--quick` run (CI size): a handful of scenarios, not statistics.**")
    a("")
    a("## Machine and versions")
    a("")
    a(
        _table(
            ["item", "value"],
            [
                ["date", m["date_utc"]],
                ["CPU", f"{m['cpu_model']} ({m['nproc']} cores)"],
                [
                    "load average at start / end",
                    f"{m['load_average_at_start'][0]:.2f} / {m['load_average_at_end'][0]:.2f}",
                ],
                ["platform", m["platform"]],
                ["python", m["python"]],
                ["numpy / scipy / matplotlib", f"{m['numpy']} / {m['scipy']} / {m['matplotlib']}"],
                ["ompl", m.get("ompl", "n/a")],
                [
                    "uavplan",
                    f"{m['uavplan']} (git {m['git_commit']}, core built "
                    f"{m.get('uavplan_core_built', 'n/a')})",
                ],
                ["rustc", m["rustc"]],
                ["wall time of this run", f"{res['wall_time_s']:.0f} s"],
            ],
        )
    )
    a("")
    a(
        "Latencies are wall-clock times on a shared machine, measured serially (one mission at a "
        "time); the load average above says how busy it was."
    )
    a("")
    a("## Headline")
    a("")
    for h in res["headline"]:
        a(f"- {h}")
    a("")

    # Study 1
    a("## 1. Success rate, constraint violations and latency")
    a("")
    a(
        f"Paper random fields (40–60 circles of radius 4–7): {cfg['paper_fields']} seeds for the length "
        f"objective, {cfg['paper_fields_other']} for time and energy; dense fields (80–120 circles of "
        f"radius 2–5, corridor checked): {cfg['dense_fields']} seeds per objective; m = 4: "
        f"{cfg['m4_fields']} paper fields. Studies 1–7 use the planner's default guidance "
        f"(`{res['uavplan_defaults'].get('guidance', 'paper')}`; study 8 compares both modes) and viability "
        f"tail ({res['uavplan_defaults'].get('viability_tail', 0)}; study 8 also runs without it). "
        "Start policy `paper` solves the paper's three starts (and "
        "more when all fail) and keeps the best; `first_feasible` stops at the first feasible one "
        f"(the planner's default is `{res['uavplan_defaults'].get('start_policy', 'paper')}`). "
        "*Violations* are counted by the independent verifier on every committed path (arrived or not) "
        "and must be 0. *Short last segment* counts arriving missions whose final segment is shorter "
        "than `min_length`: the planner's documented arrival fallback when the goal is closer than "
        "`min_length` and no full-length arrival exists (`short_last` in crates/planner/src/horizon/mod.rs). "
        "The verifier flags it as a length violation; it is listed here instead of under violations, and "
        "nothing else is exempted. Latency is per receding-horizon window (`wall_time_ms` of the core); "
        "flight time is the median over arriving missions."
    )
    a("")
    rows = []
    for r in st["success"]["rows"]:
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())) or "–"
        rows.append(
            [
                r["label"],
                r["objective"],
                r["policy"],
                f"{r['arrived']}/{r['missions']} ({_pct(r['arrival_rate'])})",
                r["violations"],
                r.get("short_last_segment", 0),
                r["window_ms_p50"],
                r["window_ms_p95"],
                r["window_ms_p99"],
                r["starts_per_window"],
                r["flight_time_median_s"],
                r["mission_wall_median_s"],
                fails,
            ]
        )
    a(
        _table(
            [
                "set",
                "objective",
                "policy",
                "arrived",
                "violations",
                "short last segment",
                "window p50 ms",
                "p95 ms",
                "p99 ms",
                "starts/window",
                "flight time median s",
                "mission wall median s",
                "failures",
            ],
            rows,
        )
    )
    a("")
    fails: dict[str, list[str]] = {}
    for x in res["missions"]:
        if (
            x["set"] in ("paper", "dense")
            and x.get("guidance", "paper") == sc.DEFAULT_GUIDANCE
            and not x["full_knowledge"]
            and not x["reached_goal"]
        ):
            k = f"{x['set']} m={x['m']}, {x['objective']}, `{x['policy']}`"
            fails.setdefault(k, []).append(str(x["seed"]))
    if fails:
        a(
            "Seeds that did not arrive (end statuses in the *failures* column; the paper's fields are "
            "not guaranteed to be flyable under the turn-radius and segment-length limits, and m = 1, 2 "
            "come from study 6):"
        )
        a("")
        for k, v in fails.items():
            a(f"- {k}: {', '.join(v)}")
        a("")
    a("![latency histogram](img/latency.png)")
    a("")
    a("![example mission](img/mission.png)")
    a("")

    # Study 2
    s2 = st["slsqp"]
    a("## 2. Speed-up against the SLSQP re-implementation of the paper")
    a("")
    a(
        f"The same {len(s2['fields'])} paper fields (seeds {s2['fields'][0]}–{s2['fields'][-1]}), length "
        "objective, m = 3, in the same run. The baseline is `bench/slsqp_baseline.py`: scipy SLSQP "
        "with analytic gradients, clearance imposed at 21 samples per segment, the paper's three "
        "starts (and, as a rescue variant, 8 extra starts fanned around the heading, on fewer fields "
        "because it is slow). *Clipping* counts paths whose dense/exact clearance is below −1e-6 m, i.e. "
        "they cut an obstacle between the samples their own constraints looked at."
    )
    a("")
    rows = [
        [
            r["planner"],
            r["missions"],
            r["arrived"],
            ", ".join(r["statuses"]),
            r["windows"],
            r["window_ms_p50"],
            r["window_ms_p95"],
            r["violations"],
            f"{r['paths_clipping_between_samples']}/{r['paths_with_segments']}",
            None if r["worst_clip_m"] is None else 1e3 * r["worst_clip_m"],
            r["length_median_m_arrived"],
            r["mission_wall_median_s"],
        ]
        for r in s2["rows"]
    ]
    a(
        _table(
            [
                "planner",
                "missions",
                "arrived",
                "end statuses",
                "windows",
                "window p50 ms",
                "p95 ms",
                "verifier violations",
                "paths clipping",
                "worst clearance mm",
                "length median m (arrived)",
                "mission wall median s",
            ],
            rows,
        )
    )
    a("")
    sp = s2["speedup_window_p50"]
    a(
        "Median per-window speed-up over the faithful baseline: "
        + ", ".join(f"`{k}` {_f(v, 1)}×" for k, v in sp.items())
        + " (baseline median / ours median). Missions that stop early contribute only the windows "
        "they planned."
    )
    a("")

    # Study 3
    s3 = st["bound"]
    a("## 3. Against the physical lower bound")
    a("")
    a(
        "The exact shortest collision-free path among the static circles (`bench/tangent_graph.py`, "
        "ignoring turn and speed limits) bounds the length L* from below; from it, time ≥ L*/V_max "
        f"(V_max = {s3['v_max']:.0f} m/s) and energy ≥ L*·(D/η)_opt ((D/η)_opt = "
        f"{s3['energy_per_metre_opt']:.3f} J/m). Ratio = achieved value / bound for the objective "
        "being minimised, over arriving paper fields."
    )
    a("")
    a(
        _table(
            ["objective", "policy", "fields", "median", "mean", "p90", "max"],
            [
                [
                    r["objective"],
                    r["policy"],
                    r["fields"],
                    r["ratio_median"],
                    r["ratio_mean"],
                    r["ratio_p90"],
                    r["ratio_max"],
                ]
                for r in s3["rows"]
            ],
        )
    )
    a("")

    # Study 4
    s4 = st["tables"]
    a("## 4. Tables 1 and 2")
    a("")
    a(
        "Table 1: the Figure 10 scenario (two r = 10 circles crossing the diagonal), each objective, "
        "start policy `paper`. `paper` variant: ±4 m/s as printed; `code` variant: ±5 m/s as in the "
        "authors' code. The paper's figures are beside ours. Energy uses the paper's η(V), which drops "
        "to 1e-5 at 20 m/s: a path whose peak speed crosses 20 m/s (see *max speed*) has a huge energy."
    )
    a("")

    def trow(r: dict[str, Any]) -> list[Any]:
        return [
            r["scenario"],
            r["objective"],
            r["status"],
            r["time_s"],
            r["paper_time_s"],
            r["length_m"],
            r["paper_length_m"],
            r["energy_J"],
            r["paper_energy_J"],
            r["min_clearance_m"],
            r["max_speed"],
            _viol(r),
        ]

    hdr = [
        "scenario",
        "minimise",
        "status",
        "time s",
        "paper",
        "length m",
        "paper",
        "energy J",
        "paper",
        "clearance m",
        "max speed m/s",
        "violations",
    ]
    a(_table(hdr, [trow(r) for r in s4["table1"]]))
    a("")
    instantaneous = res["uavplan_defaults"]["limits"].get("instantaneous_speed_limits", False)
    a(
        "Flight time is a whole number of 1 s segments, so time differences come in steps of one "
        + (
            "segment. `instantaneous_speed_limits` is on (the planner's default in this run): the speed "
            "at every instant lies within [`min_length`, `max_length`] / `segment_time`."
            if instantaneous
            else "segment. `instantaneous_speed_limits` is off (the paper's method, and the planner's "
            "default in this run): `max_length` bounds the mean speed of a segment, not its peak."
        )
    )
    a("")
    a("Table 2 analogue: one static paper field (seed 1), each objective.")
    a("")
    a(_table(hdr, [trow(r) for r in s4["table2"]]))
    a("")

    # Study 5
    s5 = st["full_knowledge"]
    a("## 5. Receding horizon against full knowledge")
    a("")
    a(
        f"Paper fields 1–{cfg['fk_fields']}, start policy `paper`. Full knowledge optimises the whole "
        "mission at once with every obstacle known (`uavplan.plan_full_knowledge`). Gap = (receding − "
        "full) / full of the objective being minimised, over fields where both arrive. A negative gap "
        "means the local optimiser of the whole mission ended in a worse local optimum than the "
        "receding horizon."
    )
    a("")
    a(
        _table(
            [
                "objective",
                "fields",
                "full knowledge arrived",
                "compared",
                "mean gap %",
                "median %",
                "min %",
                "max %",
                "paper %",
            ],
            [
                [
                    r["objective"],
                    r["fields"],
                    r["fk_arrived"],
                    r["compared"],
                    r["gap_mean_pct"],
                    r["gap_median_pct"],
                    r["gap_min_pct"],
                    r["gap_max_pct"],
                    r["paper_gap_pct"],
                ]
                for r in s5["rows"]
            ],
        )
    )
    a("")

    # Study 6
    s6 = st["figure7"]
    a("## 6. Figure 7: segments per window")
    a("")
    a(
        "m = planned segments per window, length objective, start policy `paper`; planning time is "
        "the sum of the windows' times."
    )
    a("")
    a(
        _table(
            ["field", "m", "status", "length m", "planning time s", "window p50 ms", "violations"],
            [
                [
                    f"paper_random-{r['seed']}",
                    r["m"],
                    r["status"],
                    r["length_m"],
                    r["compute_ms_total"] / 1e3,
                    r["window_ms_p50"],
                    _viol(r),
                ]
                for r in s6["rows"]
            ],
        )
    )
    a("")
    a("![Figure 7](img/figure7.png)")
    a("")
    ompl_section(res, a)
    guidance_section(res, a)
    study_safety.section(res, a, _table)
    a("## Not included")
    a("")
    if not (st.get("ompl") or {}).get("available"):
        a("- OMPL (study 7) is not run: the `ompl` module is not installed here (`pip install ompl`).")
    a(
        "- Scenario documents of this run are in `bench/out/scenarios/` (seeded, regenerated by the "
        "command); per-mission results are in `docs/benchmarks.json`."
    )
    a("")
    return "\n".join(L)


def guidance_section(res: dict[str, Any], a: Callable[[str], None]) -> None:
    s8 = res["studies"].get("guidance")
    if not s8:
        return
    a("## 8. Guidance: shortest-path cost-to-go against the straight line")
    a("")
    a(
        "`guidance: paper` scores the way from a window's end to the goal by the straight line, as the "
        "paper does; `shortest_path` by the exact shortest path around the static obstacles seen so far "
        "(circle tangent graph in the core, `crates/planner/src/guidance.rs`), with a guide-following "
        "start and the stuck detector. Sets: the trap scenarios (`uavplan.trap_scenarios()`: five "
        "U-shaped walls of overlapping circles opening toward the start, three walls with one gap near "
        "an end, a baffle, and three dead ends deeper than the field of view, which the aircraft enters "
        "before it sees their end and must turn round inside), the dense fields and the paper "
        "fields, every objective, both start policies. "
        "Every committed path is checked by the independent verifier. *Objective ratio* is the mean of "
        "guided / paper of the optimised quantity (length m, flight time s, energy J) over the fields "
        "both modes finish; *p50 ratio* is guided / paper of the median window time, same run. "
        "`shortest_path+hold` also turns on the room-to-hold preference (`room_to_hold`: prefer plans "
        "that end with a clear holding circle), and `shortest_path+notail` turns the viability tail off "
        "(`viability_tail: 0`; a tail of n makes each window also find n more flyable, unscored "
        "segments beyond its m, so that it does not end where no next window can go on); the other modes "
        f"run at the defaults (viability tail {res['uavplan_defaults'].get('viability_tail', 0)}"
        + _backups(res["uavplan_defaults"])
        + ")."
    )
    a("")
    rows = []
    for c in s8["comparisons"]:
        rows.append(
            [
                c["set"],
                c["objective"],
                f"`{c['policy']}`",
                f"`{c.get('guided', 'shortest_path')}`",
                f"{c['arrived_paper']}/{c['fields']}",
                f"{c['arrived_guided']}/{c['fields']}",
                c["both_arrived"],
                _f(c["objective_ratio_mean"], 3),
                _f(c.get("objective_ratio_median"), 3),
                _f(c["window_p50_paper_ms"], 2),
                _f(c["window_p50_guided_ms"], 2),
                _f(c["window_p50_ratio"], 2),
            ]
        )
    a(
        _table(
            [
                "set",
                "objective",
                "policy",
                "guided mode",
                "arrived, paper",
                "arrived, guided",
                "both arrived",
                "objective ratio (mean)",
                "(median)",
                "window p50 ms, paper",
                "window p50 ms, guided",
                "p50 ratio",
            ],
            rows,
        )
    )
    a("")
    vio = sum(r["violations"] for r in s8["rows"])
    rer = sum(r.get("reroutes", 0) for r in s8["rows"] if r["guidance"] != "paper")
    a(f"Verifier violations over every mission of this study: {vio}. Re-routes by the stuck detector: {rer}.")
    a("")
    fails = [
        f"{r['set']}, {r['objective']}, `{r['policy']}`, `{r['guidance']}`: "
        + ", ".join(map(str, r["failed"]))
        for r in s8["rows"]
        if r["failed"]
    ]
    if fails:
        a("Missions that did not arrive (trap indices or seeds):")
        a("")
        for f in fails:
            a(f"- {f}")
        a("")


def guidance_summary(s8: dict[str, Any]) -> dict[str, Any]:
    """The issue's bar, per start policy: guided arrival on traps + dense, the optimised objective
    on paper fields (guided / paper, mean over objectives and fields), window p50 ratio."""
    out: dict[str, Any] = {}
    for guided in sc.GUIDANCE[1:]:
        for pol in sc.POLICIES:
            mine = [
                c
                for c in s8["comparisons"]
                if c.get("guided", "shortest_path") == guided and c["policy"] == pol
            ]
            hard = [c for c in mine if c["set"] in ("trap", "dense")]
            paper = [c for c in mine if c["set"] == "paper"]
            ratios = [c["objective_ratio_mean"] for c in paper if c["objective_ratio_mean"] is not None]
            medians = [c.get("objective_ratio_median") for c in paper if c.get("objective_ratio_median")]
            out[f"{guided}, {pol}"] = {
                "guided": guided,
                "policy": pol,
                "hard_missions": sum(c["fields"] for c in hard),
                "hard_arrived_guided": sum(c["arrived_guided"] for c in hard),
                "hard_arrived_paper": sum(c["arrived_paper"] for c in hard),
                "paper_objective_ratio": sc.mean(ratios),
                "paper_objective_ratio_median": sc.med(medians),
                "paper_arrived_guided": sum(c["arrived_guided"] for c in paper),
                "paper_arrived_paper": sum(c["arrived_paper"] for c in paper),
                "paper_fields": sum(c["fields"] for c in paper),
                "window_p50_ratio_median": sc.med(
                    c["window_p50_ratio"] for c in mine if c["window_p50_ratio"]
                ),
            }
    return out


def ompl_section(res: dict[str, Any], a: Callable[[str], None]) -> None:
    s7 = res["studies"].get("ompl")
    if not s7 or not s7.get("available"):
        return
    c, sm = s7["config"], s7["summary"]
    a("## 7. Sampling-based reference: OMPL RRT*")
    a("")
    a(
        f"OMPL {c['version']} `{c['planner']}` (`bench/ompl_baseline.py`) on paper fields "
        f"{s7['fields'][0]}–{s7['fields'][-1]} in the same run: a point in a 2-D real vector space over "
        f"[{c['bounds'][0]:g}, {c['bounds'][1]:g}]², states valid outside every static circle, and a motion "
        "validator that is exact for straight segments (closest point of the segment to each centre ≥ "
        f"radius), path length objective, a fixed budget of {c['time_budget_s']:g} s per field, OMPL's "
        f"global seed {c['seed']}. RRT* is anytime: it refines its path until the budget runs out, so its "
        "planning time is the budget; *first solution* is when its best cost first became finite. Each "
        "polyline is re-checked by `bench/verifier.py` (segments as straight quadratic Béziers, exact "
        "closest approach plus dense samples). It ignores turn radius, speed and timing: every *corner* (a "
        "vertex where the polyline turns) has infinite curvature and breaks the "
        f"{res['uavplan_defaults']['limits']['min_turn_radius']:g} m minimum turn radius. *Ratio* = length / "
        "tangent-graph lower bound (study 3); ours is the length-objective receding-horizon mission on the "
        "same field, compared over the fields where both reached the goal."
    )
    a("")
    a(
        _table(
            [
                "solved",
                "verifier violations",
                "min clearance mm",
                "ratio median",
                "p90",
                "max",
                "first solution median ms",
                "max ms",
                "planning time median s",
                "iterations median",
                "paths with corners",
                "corners median (max)",
                "sharpest turn median °",
            ],
            [
                [
                    f"{sm['solved']}/{sm['fields']} ({_pct(sm['success_rate'])})",
                    sm["violations"],
                    None if sm["min_clearance"] is None else 1e3 * sm["min_clearance"],
                    _f(sm["ratio_median"], 3),
                    _f(sm["ratio_p90"], 3),
                    _f(sm["ratio_max"], 3),
                    None if sm["first_solution_median_s"] is None else 1e3 * sm["first_solution_median_s"],
                    None if sm["first_solution_max_s"] is None else 1e3 * sm["first_solution_max_s"],
                    sm["planning_time_median_s"],
                    _f(sm["iterations_median"], 0),
                    f"{sm['paths_with_corners']}/{sm['solved']}",
                    f"{_f(sm['corners_median'], 0)} ({_f(sm['corners_max'], 0)})",
                    _f(sm["max_turn_deg_median"], 0),
                ]
            ],
        )
    )
    a("")
    a(
        _table(
            [
                "ours (policy)",
                "fields compared",
                "OMPL ratio median",
                "ours ratio median",
                "fields where ours is shorter",
            ],
            [
                [
                    f"`{pol}`",
                    v["fields"],
                    _f(v["ompl_ratio_median"], 3),
                    _f(v["ours_ratio_median"], 3),
                    v["ours_shorter"],
                ]
                for pol, v in sm["compare"].items()
            ],
        )
    )
    a("")
    fails = [str(r["seed"]) for r in s7["per_field"] if not r["success"]]
    if fails:
        a(f"Fields OMPL did not solve within the budget: {', '.join(fails)}.")
        a("")


def headline(st: dict[str, Any]) -> list[str]:
    out = []
    for r in st["success"]["rows"]:
        if r["objective"] == "length" and r["m"] == 3:
            out.append(
                f"{r['set']} fields, length, `{r['policy']}`: arrived {r['arrived']}/{r['missions']} "
                f"({_pct(r['arrival_rate'])}), verifier violations {r['violations']}, window latency "
                f"p50 {_f(r['window_ms_p50'], 1)} ms / p95 {_f(r['window_ms_p95'], 1)} ms / p99 "
                f"{_f(r['window_ms_p99'], 1)} ms."
            )
    allrows = st["success"]["rows"]
    tot = sum(r["missions"] for r in allrows)
    arr = sum(r["arrived"] for r in allrows)
    vio = sum(r["violations"] for r in allrows)
    short = sum(r.get("short_last_segment", 0) for r in allrows)
    out.append(
        f"All study-1 missions: {arr}/{tot} arrived, {vio} verifier violations "
        f"({short} arrivals end with the documented short last segment)."
    )
    sp = st["slsqp"]["speedup_window_p50"]
    base = st["slsqp"]["rows"][len(sc.POLICIES)]
    ours = st["slsqp"]["rows"][0]
    text = (
        "Per-window speed-up over the SLSQP re-implementation (median/median, same fields, same run): "
        + ", ".join(f"`{k}` {_f(v, 1)}×" for k, v in sp.items() if "rescued" not in k)
        + f". On those {base['missions']} fields ours arrived {ours['arrived']}/{ours['missions']}, the "
        f"faithful baseline {base['arrived']}/{base['missions']}, and "
        f"{base['paths_clipping_between_samples']}/{base['paths_with_segments']} of the baseline's paths "
        "clip an obstacle between its 21 samples"
    )
    if len(st["slsqp"]["rows"]) > len(sc.POLICIES) + 1:
        resc = st["slsqp"]["rows"][len(sc.POLICIES) + 1]
        text += (
            f"; with 8 extra starts it arrived {resc['arrived']}/{resc['missions']}, its median window "
            "taking "
            + " / ".join(f"{_f(v, 0)}×" for k, v in sp.items() if "rescued" in k)
            + " ours (`paper` / `first_feasible`)"
        )
    out.append(text + ".")
    gaps = ", ".join(
        f"{r['objective']} {_f(r['gap_mean_pct'], 1)}% (paper {r['paper_gap_pct']}%)"
        for r in st["full_knowledge"]["rows"]
    )
    out.append(f"Mean gap of the receding horizon over full knowledge: {gaps}.")
    for r in st["bound"]["rows"]:
        if r["objective"] == "length":
            out.append(
                f"Length / shortest-path lower bound, `{r['policy']}`: median {_f(r['ratio_median'], 3)}, "
                f"max {_f(r['ratio_max'], 3)} over {r['fields']} arriving fields."
            )
    s7 = st.get("ompl")
    if s7 and s7.get("available"):
        sm, c = s7["summary"], s7["config"]
        cmp = sm["compare"]["paper"]
        first_ms = 1e3 * (sm["first_solution_median_s"] or math.nan)
        out.append(
            f"OMPL `{c['planner']}` ({c['time_budget_s']:g} s per field, exact segment checks): solved "
            f"{sm['solved']}/{sm['fields']}, verifier violations {sm['violations']}, length / lower "
            f"bound median {_f(cmp['ompl_ratio_median'], 3)} against ours (`paper`) "
            f"{_f(cmp['ours_ratio_median'], 3)} on the {cmp['fields']} fields both solved; first solution "
            f"median {_f(first_ms, 1)} ms; {sm['paths_with_corners']}/{sm['solved']} polylines have corners "
            f"(median {_f(sm['corners_median'], 0)}), each breaking the turn radius."
        )
    s8 = st.get("guidance")
    if s8:
        for g in guidance_summary(s8).values():
            out.append(
                f"Guidance `{g['guided']}` vs `paper`, `{g['policy']}`: trap + dense scenarios arrived "
                f"{g['hard_arrived_guided']}/{g['hard_missions']} vs {g['hard_arrived_paper']}/"
                f"{g['hard_missions']}; paper fields {g['paper_arrived_guided']}/{g['paper_fields']} vs "
                f"{g['paper_arrived_paper']}/{g['paper_fields']}, optimised objective guided / paper "
                f"{_f(g['paper_objective_ratio'], 3)} (mean; median "
                f"{_f(g['paper_objective_ratio_median'], 3)}; fields both finish); median window time "
                f"{_f(g['window_p50_ratio_median'], 2)}× paper mode's."
            )
    return out


# ---------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------


def run_all(out: Path, quick: bool = False, scenario_dir: Path | None = None) -> dict[str, Any]:
    cfg = sc.Config.quick_() if quick else sc.Config.full()
    began = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    mach = machine()
    scenario_dir = scenario_dir or (ROOT / "bench" / "out" / "scenarios")
    written = scenarios.write_scenarios(
        scenario_dir, seeds=range(1, cfg.dense_fields + 1), objectives=cfg.objectives
    )
    for obj in cfg.objectives:  # the paper fields beyond the dense seeds
        n = cfg.paper_fields if obj == "length" else cfg.paper_fields_other
        for seed in range(cfg.dense_fields + 1, n + 1):
            doc = scenarios.paper_random(seed, obj)
            path = scenario_dir / f"{doc['name']}.json"
            path.write_text(json.dumps(doc, indent=2) + "\n")
            written.append(path)
    progress = sc.Progress(sc.planned_units(cfg))
    run = sc.Runner(progress)
    studies: dict[str, Any] = {}
    studies["success"] = sc.study_success(run, cfg)
    studies["slsqp"] = sc.study_slsqp(run, cfg, progress)
    studies["bound"] = sc.study_bound(run, cfg)
    studies["tables"] = sc.study_tables(run, cfg)
    studies["full_knowledge"] = sc.study_full_knowledge(run, cfg)
    studies["figure7"] = sc.study_figure7(run, cfg)
    studies["ompl"] = sc.study_ompl(run, cfg, progress)
    studies["guidance"] = sc.study_guidance(run, cfg)
    studies["safety"] = study_safety.study_safety(run, cfg)
    progress.close()
    mach["load_average_at_end"] = list(os.getloadavg())

    ex = run.mission(*EXAMPLE)
    res = {
        "machine": mach,
        "config": cfg.to_dict(),
        "scenario_files": len(written),
        "uavplan_defaults": uavplan.defaults(),
        "studies": studies,
        "missions": [x.summary() for x in run.cache.values()],
        "example_mission": {
            "key": list(EXAMPLE),
            "length": ex.metrics.get("length"),
            "control_points": np.round(ex.control_points, 6).tolist(),
        },
        "wall_time_s": time.perf_counter() - began,
    }
    render(res, out)
    return res


# ---------------------------------------------------------------------------
# The README's headline table
# ---------------------------------------------------------------------------

README = ROOT / "README.md"
HEADLINE_START = "<!-- headline:start -->"
HEADLINE_END = "<!-- headline:end -->"


def _backups(defaults: dict[str, Any]) -> str:
    """How a run's defaults set backups, for the run descriptions; nothing for a run from before
    backups (issue 17), whose planner had none."""
    if "backup" not in defaults:
        return ""
    if not defaults["backup"]:
        return ", backups off"
    return f", backups on with a {defaults.get('hold_horizon', 0):g} s hold horizon"


def headline_table(res: dict[str, Any]) -> str:
    """The README's one table of measured figures: study 1 at the planner's defaults (start
    policy, segments per window), per objective, and study 4's gap to full knowledge."""
    d = res["uavplan_defaults"]
    pol, m = d.get("start_policy", "first_feasible"), d.get("segments_per_window", 3)
    rows = {
        (r["set"], r["objective"]): r
        for r in res["studies"]["success"]["rows"]
        if r["policy"] == pol and r["m"] == m
    }
    gaps = {r["objective"]: r for r in res["studies"]["full_knowledge"]["rows"]}
    body = []
    for obj in res["config"]["objectives"]:
        paper, dense = rows.get(("paper", obj)), rows.get(("dense", obj))
        if paper is None or dense is None:
            continue
        gap = gaps.get(obj)
        body.append(
            [
                obj,
                f"{paper['arrived']}/{paper['missions']}",
                f"{dense['arrived']}/{dense['missions']}",
                str(paper["violations"] + dense["violations"]),
                f"{_f(paper['window_ms_p50'], 2)} / {_f(paper['window_ms_p99'], 1)}",
                "–" if gap is None else f"{_f(gap['gap_mean_pct'], 1)}% ({gap['paper_gap_pct']}%)",
            ]
        )
    m_ = res["machine"]
    return "\n".join(
        [
            _table(
                [
                    "objective",
                    "paper fields arrived",
                    "dense fields arrived",
                    "verifier violations",
                    "window p50 / p99 ms (paper fields)",
                    "gap to full knowledge: ours (the paper's)",
                ],
                body,
            ),
            "",
            f"Defaults (`{pol}`, m = {m}, guidance `{d.get('guidance', 'paper')}`, viability tail "
            f"{d.get('viability_tail', 0)}{_backups(d)}); {m_['nproc']} shared cores, "
            f"git {m_['git_commit']}, {m_['date_utc']}. Rendered from docs/benchmarks.json by "
            "`python -m bench render`.",
        ]
    )


def readme_with_headline(text: str, res: dict[str, Any]) -> str:
    """``text`` (the README) with the table between the headline markers rendered from ``res``."""
    start, end = text.find(HEADLINE_START), text.find(HEADLINE_END)
    if start < 0 or end < start:
        raise ValueError(f"the README has no {HEADLINE_START} ... {HEADLINE_END} block")
    return text[: start + len(HEADLINE_START)] + "\n" + headline_table(res) + "\n" + text[end:]


def render(res: dict[str, Any], out: Path) -> None:
    """Write benchmarks.json, the plots and benchmarks.md from a results dict (or a saved
    benchmarks.json: ``python -m bench render`` re-renders without re-running). Rendering into
    the repository's docs/ also refreshes the README's headline table."""
    res["headline"] = headline(res["studies"])
    (out / "benchmarks.json").write_text(json.dumps(res, indent=1, default=_json_default) + "\n")
    img = out / "img"
    img.mkdir(parents=True, exist_ok=True)
    plot_latency(res, img / "latency.png")
    plot_mission(res, img / "mission.png")
    plot_figure7(res["studies"]["figure7"]["rows"], img / "figure7.png")
    (out / "benchmarks.md").write_text(markdown(res))
    if out.resolve() == (ROOT / "docs").resolve() and README.exists():
        README.write_text(readme_with_headline(README.read_text(), res))


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
