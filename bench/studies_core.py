"""The benchmark studies behind ``python -m bench all`` (docs/benchmarks.md).

Every study plans through the installed ``uavplan`` module (the Rust core)
and checks every committed path with the independent :mod:`bench.verifier`.
Missions are cached per (field, objective, start policy, m), so the studies
that look at the same missions (success, speed-up, lower bound, full
knowledge) reuse one run of each, measured in the same process.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import uavplan
from uavplan import scenarios

from bench import ompl_baseline
from bench.slsqp_baseline import BaselineConfig
from bench.slsqp_baseline import plan_mission as slsqp_plan_mission
from bench.tangent_graph import scenario_bound
from bench.verifier import optimal_energy_per_metre, verify_mission

OBJECTIVES = ("length", "time", "energy")
POLICIES = ("paper", "first_feasible")
#: Studies 1-7 run the planner's default guidance; study 8 compares both.
DEFAULT_GUIDANCE: str = uavplan.defaults()["guidance"]

#: Table 1 of the paper (Figure 10 scenario): objective -> (time s, length m, energy J).
PAPER_TABLE1 = {
    "length": (14.0, 141.42, 634.96),
    "time": (10.0, 148.14, 554.26),
    "energy": (11.0, 141.42, 515.55),
}
#: Sec. III.D: mean gap of the receding horizon over full knowledge, per objective (%).
PAPER_FK_GAP = {"length": 3.3, "time": 0.9, "energy": 2.6}


@dataclass
class Config:
    """Counts of every study; ``quick()`` is the CI size, ``full()`` the one for people."""

    paper_fields: int = 100  # study 1, length objective
    paper_fields_other: int = 100  # study 1, time and energy objectives
    dense_fields: int = 20  # study 1, per objective
    m4_fields: int = 30  # study 1 at m = 4, length objective
    objectives: tuple[str, ...] = OBJECTIVES
    slsqp_fields: int = 5  # study 2, faithful baseline (3 starts)
    slsqp_rescued_fields: int = 2  # study 2, baseline with 8 extra starts
    slsqp_max_windows: int = 80
    fk_fields: int = 10  # study 5
    fk_objectives: tuple[str, ...] = OBJECTIVES
    fig7_seeds: tuple[int, ...] = (1, 2)
    fig7_m: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    table1_objectives: tuple[str, ...] = OBJECTIVES
    ompl_fields: int = 100  # study 7, paper fields 1..n (length objective's set)
    ompl_time_budget_s: float = 1.0  # study 7, per field
    ompl_planner: str = "RRTstar"
    guidance_traps: tuple[int, ...] = tuple(range(12))  # study 8, indices into trap_scenarios()
    guidance_dense_fields: int = 20  # study 8, per objective
    guidance_paper_fields: int = 100  # study 8, length; time and energy use paper_fields_other
    quick: bool = False

    @classmethod
    def full(cls) -> Config:
        return cls()

    @classmethod
    def quick_(cls) -> Config:
        return cls(
            paper_fields=2,
            paper_fields_other=1,
            dense_fields=1,
            m4_fields=1,
            objectives=("length", "energy"),
            slsqp_fields=1,
            slsqp_rescued_fields=0,
            slsqp_max_windows=2,
            fk_fields=1,
            fk_objectives=("length",),
            fig7_seeds=(1,),
            fig7_m=(1, 2, 3),
            ompl_fields=2,
            ompl_time_budget_s=0.1,
            guidance_traps=(1, 5),
            guidance_dense_fields=1,
            guidance_paper_fields=2,
            quick=True,
        )

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


# ---------------------------------------------------------------------------
# Progress
# ---------------------------------------------------------------------------


class Progress:
    """A hand-rolled progress bar on stderr (one line, redrawn)."""

    def __init__(self, total: int, stream=None, width: int = 30) -> None:
        self.total = max(1, total)
        self.done = 0
        self.stream = stream or sys.stderr
        self.width = width
        self.began = time.perf_counter()
        self.label = ""

    def step(self, label: str = "", n: int = 1) -> None:
        self.done = min(self.total, self.done + n)
        self.label = label or self.label
        self.draw()

    def draw(self) -> None:
        frac = self.done / self.total
        fill = int(round(frac * self.width))
        el = time.perf_counter() - self.began
        eta = el / frac - el if frac > 0 else float("nan")
        eta_s = f"{eta:5.0f}s" if math.isfinite(eta) else "    ?"
        bar = "#" * fill + "-" * (self.width - fill)
        line = f"\r[{bar}] {self.done}/{self.total} {el:5.0f}s eta {eta_s} {self.label[:40]:<40}"
        self.stream.write(line)
        self.stream.flush()

    def close(self) -> None:
        self.done = self.total
        self.draw()
        self.stream.write("\n")
        self.stream.flush()


# ---------------------------------------------------------------------------
# Missions
# ---------------------------------------------------------------------------


def pct(values: Iterable[float], q: float) -> float | None:
    v = list(values)
    if not v:
        return None
    return float(np.percentile(np.asarray(v, float), q))


def med(values: Iterable[float]) -> float | None:
    v = list(values)
    return float(statistics.median(v)) if v else None


def mean(values: Iterable[float]) -> float | None:
    v = list(values)
    return float(statistics.fmean(v)) if v else None


def scenario(
    kind: str,
    seed: int,
    objective: str,
    policy: str = "paper",
    m: int = 3,
    guidance: str = DEFAULT_GUIDANCE,
) -> dict[str, Any]:
    if kind == "trap":
        doc = uavplan.trap_scenarios(objective)[seed]
    elif kind == "paper":
        doc = scenarios.paper_random(seed, objective)
    elif kind == "dense":
        doc = scenarios.dense(seed, objective)
    elif kind in ("figure10", "figure9"):
        variant = "paper" if seed == 0 else "code"
        doc = getattr(scenarios, kind)(variant, objective)
    else:
        raise ValueError(kind)
    doc["start_policy"] = policy
    doc["segments_per_window"] = m
    # "<mode>+hold" / "<mode>+notail": that guidance with the room-to-hold
    # preference on, or without the viability tail (study 8). "<mode>+paper_model":
    # the paper's flight model, for the reproductions (Table 1, the SLSQP
    # comparison): mean speeds bounded per segment, no backup.
    mode, _, extra = guidance.partition("+")
    doc["guidance"] = mode
    if extra == "hold":
        doc["room_to_hold"] = True
    elif extra == "notail":
        doc["viability_tail"] = 0
    elif extra == PAPER_MODEL:
        doc["limits"] = {**doc["limits"], "instantaneous_speed_limits": False}
        doc["backup"] = False
    elif extra == BEFORE_BACKUPS:
        doc["limits"] = {**doc["limits"], "instantaneous_speed_limits": False}
        doc["backup"] = False
        doc["viability_tail"] = 1
    elif extra:
        raise ValueError(guidance)
    return doc


#: The guidance suffix of the paper-reproduction runs (see `scenario`).
PAPER_MODEL = "paper_model"

#: The guidance suffix of the planner before issue 17: the paper's flight model and a
#: viability tail of one segment (study 9).
BEFORE_BACKUPS = "before"


@dataclass
class Mission:
    """One planned mission, verified."""

    key: tuple[str, int, str, str, int, str]  # set, seed, objective, policy, m, guidance
    status: str
    reached: bool
    reason: str | None
    metrics: dict[str, Any]
    wall_s: float
    window_ms: list[float]
    starts_tried: int
    violations: list[str]
    verifier_clearance: float
    max_speed: float
    control_points: np.ndarray = field(repr=False)
    full_knowledge: bool = False
    window_outcomes: list[str] = field(default_factory=list)  # planned, flew_previous_plan, held, failed
    window_solves: list[int] = field(default_factory=list)
    short_last: bool = False  # ended with the documented short arrival segment
    reroutes: int = 0  # corridors the stuck detector gave up

    def summary(self) -> dict[str, Any]:
        kind, seed, obj, pol, m, guidance = self.key
        return {
            "set": kind,
            "seed": seed,
            "objective": obj,
            "policy": pol,
            "m": m,
            "guidance": guidance,
            "full_knowledge": self.full_knowledge,
            "status": self.status,
            "reached_goal": self.reached,
            "reason": self.reason,
            "metrics": self.metrics,
            "wall_s": self.wall_s,
            "windows": len(self.window_ms),
            "window_ms": [round(w, 4) for w in self.window_ms],
            "window_ms_median": med(self.window_ms),
            "window_ms_max": max(self.window_ms, default=None),
            "starts_tried": self.starts_tried,
            "violations": self.violations,
            "short_last_segment": self.short_last,
            "verifier_min_clearance": self.verifier_clearance,
            "max_speed": self.max_speed,
        }


def split_arrival_fallback(rep: Any, doc: dict[str, Any], reached: bool) -> tuple[list[str], bool]:
    """The verifier's violations, less the planner's documented arrival fallback.

    When the goal is closer than ``min_length`` and no full-length arrival
    exists, the planner ends with one last segment shorter than ``min_length``
    (crates/planner/src/horizon/mod.rs, ``short_last``). The verifier flags it as
    a length violation; it is counted separately, never hidden: only that one
    message, only on the last segment of an arriving mission, only when short
    (not long).
    """
    n = rep.n_segments
    lmin = float(doc["limits"]["min_length"])
    prefix = f"segment {n - 1} arc length "
    out, short = [], False
    for v in rep.violations:
        if reached and n and v.startswith(prefix) and rep.segment_lengths[-1] < lmin:
            short = True
        else:
            out.append(v)
    return out, short


class Runner:
    """Plans and verifies missions once each; later studies reuse them."""

    def __init__(self, progress: Progress | None = None) -> None:
        self.cache: dict[tuple[Any, ...], Mission] = {}
        self.progress = progress

    def _tick(self, label: str) -> None:
        if self.progress is not None:
            self.progress.step(label)

    def mission(
        self,
        kind: str,
        seed: int,
        objective: str,
        policy: str = "paper",
        m: int = 3,
        full: bool = False,
        guidance: str = DEFAULT_GUIDANCE,
    ) -> Mission:
        key = (kind, seed, objective, policy, m, guidance)
        ck = (*key, full)
        if ck in self.cache:
            return self.cache[ck]
        doc = scenario(kind, seed, objective, policy, m, guidance)
        plan: Callable[..., Any] = uavplan.plan_full_knowledge if full else uavplan.plan_mission
        tic = time.perf_counter()
        try:
            res = plan(doc)
            wall = time.perf_counter() - tic
            d = res.to_dict()
            rep = verify_mission(d, doc, check_goal=res.reached_goal)
            violations, short_last = split_arrival_fallback(rep, doc, res.reached_goal)
            out = Mission(
                key=key,
                status=res.status,
                reached=res.reached_goal,
                reason=res.reason,
                metrics=dict(res.metrics),
                wall_s=wall,
                window_ms=[float(w["wall_time_ms"]) for w in res.windows],
                window_outcomes=[str(w["outcome"]) for w in res.windows],
                window_solves=[int(w["solves"]) for w in res.windows],
                starts_tried=sum(int(w.get("starts_tried", 0)) for w in res.windows),
                violations=violations,
                short_last=short_last,
                verifier_clearance=float(rep.min_clearance) if res.segments else float("nan"),
                max_speed=float(rep.max_speed) if res.segments else float("nan"),
                control_points=res.control_points,
                full_knowledge=full,
                reroutes=int(d.get("reroutes", 0)),
            )
        except uavplan.PlanningError as e:  # no plan at all
            out = Mission(
                key=key,
                status=type(e).__name__,
                reached=False,
                reason=e.reason,
                metrics={},
                wall_s=time.perf_counter() - tic,
                window_ms=[],
                starts_tried=0,
                violations=[],
                verifier_clearance=float("nan"),
                max_speed=float("nan"),
                control_points=np.zeros((0, 3, 2)),
                full_knowledge=full,
            )
        self.cache[ck] = out
        g = " guided" if guidance != "paper" else ""
        self._tick(f"{'fk ' if full else ''}{kind}-{seed} {objective} {policy} m={m}{g}")
        return out


def _fields(n: int) -> list[int]:
    return list(range(1, n + 1))


# ---------------------------------------------------------------------------
# Study 1: success, violations, latency
# ---------------------------------------------------------------------------


def _success_row(label: str, kind: str, obj: str, pol: str, m: int, ms: list[Mission]) -> dict[str, Any]:
    arrived = [x for x in ms if x.reached]
    lat = [w for x in ms for w in x.window_ms]
    failures: dict[str, int] = {}
    for x in ms:
        if not x.reached:
            failures[x.status] = failures.get(x.status, 0) + 1
    return {
        "label": label,
        "set": kind,
        "objective": obj,
        "policy": pol,
        "m": m,
        "missions": len(ms),
        "arrived": len(arrived),
        "arrival_rate": len(arrived) / len(ms) if ms else None,
        "missions_with_violations": sum(1 for x in ms if x.violations),
        "violations": sum(len(x.violations) for x in ms),
        "short_last_segment": sum(1 for x in ms if x.short_last),
        "windows": len(lat),
        "window_ms_p50": pct(lat, 50),
        "window_ms_p95": pct(lat, 95),
        "window_ms_p99": pct(lat, 99),
        "window_ms_max": max(lat, default=None),
        "flight_time_median_s": med(x.metrics["time"] for x in arrived),
        "length_median_m": med(x.metrics["length"] for x in arrived),
        "mission_wall_median_s": med(x.wall_s for x in ms),
        "starts_per_window": (sum(x.starts_tried for x in ms) / len(lat)) if lat else None,
        "failures": failures,
    }


def study_success(run: Runner, cfg: Config) -> dict[str, Any]:
    rows = []
    for kind in ("paper", "dense"):
        for obj in cfg.objectives:
            if kind == "paper":
                n = cfg.paper_fields if obj == "length" else cfg.paper_fields_other
            else:
                n = cfg.dense_fields
            for pol in POLICIES:
                ms = [run.mission(kind, s, obj, pol) for s in _fields(n)]
                rows.append(_success_row(f"{kind} m=3", kind, obj, pol, 3, ms))
    for pol in POLICIES:
        ms = [run.mission("paper", s, "length", pol, 4) for s in _fields(cfg.m4_fields)]
        rows.append(_success_row("paper m=4", "paper", "length", pol, 4, ms))
    return {"rows": rows}


def latencies(run: Runner, kind: str, obj: str, pol: str, m: int = 3) -> list[float]:
    return [
        w
        for (k, _s, o, p, mm, full), x in run.cache.items()
        if k == kind and o == obj and p == pol and mm == m and not full
        for w in x.window_ms
    ]


# ---------------------------------------------------------------------------
# Study 2: speed-up against the SLSQP baseline
# ---------------------------------------------------------------------------


def _baseline_row(label: str, runs: list[tuple[dict[str, Any], Any]]) -> dict[str, Any]:
    """One baseline variant's row; a run's report is None when it has no path."""
    lat = [w["wall_time_s"] * 1e3 for r, _ in runs for w in r["windows"]]
    reports = [rep for _, rep in runs if rep is not None]
    clipped = [rep for rep in reports if rep.min_clearance < -1e-6]  # beyond its own 1e-6 tolerance
    return {
        "planner": label,
        "missions": len(runs),
        "arrived": sum(1 for r, _ in runs if r["arrived"]),
        "statuses": sorted({r["status"] for r, _ in runs}),
        "windows": len(lat),
        "window_ms_p50": med(lat),
        "window_ms_p95": pct(lat, 95),
        "missions_with_violations": sum(1 for rep in reports if rep.violations),
        "violations": sum(len(rep.violations) for rep in reports),
        "paths_with_segments": sum(1 for r, _ in runs if r["segments"]),
        "paths_clipping_between_samples": len(clipped),
        "worst_clip_m": min((rep.min_clearance for rep in reports), default=None),
        "length_median_m_arrived": med(
            sum(_seg_len(s["control_points"]) for s in r["segments"]) for r, _ in runs if r["arrived"]
        ),
        "mission_wall_median_s": med(r["total_wall_time_s"] for r, _ in runs),
    }


def _seg_len(cp: list[list[float]]) -> float:
    from bench.verifier import arc_length

    return float(arc_length(np.asarray([cp], float))[0])


#: Our planner as the paper-reproduction rows run it: default guidance, the paper's model.
PAPER_MODEL_GUIDANCE = f"{DEFAULT_GUIDANCE}+{PAPER_MODEL}"


def study_slsqp(run: Runner, cfg: Config, progress: Progress | None = None) -> dict[str, Any]:
    seeds = _fields(cfg.slsqp_fields)
    rows: list[dict[str, Any]] = []
    per_field: list[dict[str, Any]] = []
    variants = [("SLSQP, paper's 3 starts", 0, seeds)]
    if cfg.slsqp_rescued_fields:
        variants.append(("SLSQP, 3 + 8 fanned starts", 8, _fields(cfg.slsqp_rescued_fields)))
    ours_by_label: dict[str, float | None] = {}
    for pol in POLICIES:
        ms = [run.mission("paper", s, "length", pol, guidance=PAPER_MODEL_GUIDANCE) for s in seeds]
        row = _success_row("ours", "paper", "length", pol, 3, ms)
        rows.append(
            {
                "planner": f"uavplan ({pol})",
                "missions": row["missions"],
                "arrived": row["arrived"],
                "statuses": sorted({x.status for x in ms}),
                "windows": row["windows"],
                "window_ms_p50": row["window_ms_p50"],
                "window_ms_p95": row["window_ms_p95"],
                "missions_with_violations": row["missions_with_violations"],
                "violations": row["violations"],
                "paths_with_segments": sum(1 for x in ms if len(x.control_points)),
                "paths_clipping_between_samples": sum(1 for x in ms if x.verifier_clearance < -1e-6),
                "worst_clip_m": min(
                    (x.verifier_clearance for x in ms if len(x.control_points)), default=None
                ),
                "length_median_m_arrived": row["length_median_m"],
                "mission_wall_median_s": row["mission_wall_median_s"],
            }
        )
        ours_by_label[pol] = row["window_ms_p50"]
    for label, extra, vseeds in variants:
        runs = []
        for s in vseeds:
            # The paper's flight model, as our rows of this study fly it.
            doc = scenario("paper", s, "length", guidance=PAPER_MODEL_GUIDANCE)
            r = slsqp_plan_mission(doc, BaselineConfig(extra_starts=extra, max_windows=cfg.slsqp_max_windows))
            # A baseline whose first window fails has no path to verify.
            rep = verify_mission(r, doc, check_goal=r["arrived"]) if r["segments"] else None
            runs.append((r, rep))
            per_field.append(
                {
                    "planner": label,
                    "seed": s,
                    "status": r["status"],
                    "windows": len(r["windows"]),
                    "wall_s": r["total_wall_time_s"],
                    "verifier_min_clearance": rep.min_clearance if rep else None,
                    "violations": rep.violations[:5] if rep else [],
                }
            )
            if progress is not None:
                progress.step(f"slsqp paper-{s} +{extra}")
        rows.append(_baseline_row(label, runs))
    base = rows[len(POLICIES)]["window_ms_p50"]
    speedups = {pol: (base / ours_by_label[pol]) if base and ours_by_label[pol] else None for pol in POLICIES}
    if len(rows) > len(POLICIES) + 1:
        b2 = rows[len(POLICIES) + 1]["window_ms_p50"]
        for pol in POLICIES:
            speedups[f"{pol}_vs_rescued"] = (b2 / ours_by_label[pol]) if b2 and ours_by_label[pol] else None
    return {"fields": seeds, "rows": rows, "per_field": per_field, "speedup_window_p50": speedups}


# ---------------------------------------------------------------------------
# Study 3: against the tangent-graph lower bound
# ---------------------------------------------------------------------------


def study_bound(run: Runner, cfg: Config) -> dict[str, Any]:
    de_opt = optimal_energy_per_metre()[0]
    lim = scenarios.DEFAULT_LIMITS
    vmax = lim["max_length"] / lim["segment_time"]
    bounds: dict[int, float] = {}
    rows = []
    for obj in cfg.objectives:
        n = cfg.paper_fields if obj == "length" else cfg.paper_fields_other
        for pol in POLICIES:
            ratios = []
            for s in _fields(n):
                x = run.mission("paper", s, obj, pol)
                if not x.reached:
                    continue
                if s not in bounds:
                    b = scenario_bound(scenario("paper", s, obj))
                    bounds[s] = b.length if b.found else float("nan")
                lb = bounds[s]
                if not math.isfinite(lb):
                    continue
                value = {
                    "length": x.metrics["length"],
                    "time": x.metrics["time"],
                    "energy": x.metrics["energy"],
                }
                bound = {"length": lb, "time": lb / vmax, "energy": lb * de_opt}[obj]
                ratios.append(value[obj] / bound)
            rows.append(
                {
                    "objective": obj,
                    "policy": pol,
                    "fields": len(ratios),
                    "ratio_median": med(ratios),
                    "ratio_mean": mean(ratios),
                    "ratio_p90": pct(ratios, 90),
                    "ratio_max": max(ratios, default=None),
                }
            )
    return {
        "rows": rows,
        "bounds_m": bounds,
        "energy_per_metre_opt": de_opt,
        "v_max": vmax,
    }


# ---------------------------------------------------------------------------
# Study 4: Tables 1 and 2
# ---------------------------------------------------------------------------


def _table_row(x: Mission, name: str, obj: str, paper: tuple[float, ...] | None) -> dict[str, Any]:
    return {
        "scenario": name,
        "objective": obj,
        "status": x.status,
        "time_s": x.metrics.get("time"),
        "length_m": x.metrics.get("length"),
        "energy_J": x.metrics.get("energy"),
        "min_clearance_m": x.metrics.get("min_clearance"),
        "max_speed": x.max_speed,
        "violations": len(x.violations),
        "short_last_segment": x.short_last,
        "paper_time_s": paper[0] if paper else None,
        "paper_length_m": paper[1] if paper else None,
        "paper_energy_J": paper[2] if paper else None,
        "window_ms_p50": med(x.window_ms),
    }


def study_tables(run: Runner, cfg: Config) -> dict[str, Any]:
    t1 = []
    for variant, seed in (("paper", 0), ("code", 1)):
        for obj in cfg.table1_objectives:
            x = run.mission("figure10", seed, obj, "paper", guidance=PAPER_MODEL_GUIDANCE)
            t1.append(_table_row(x, f"figure10-{variant}", obj, PAPER_TABLE1[obj]))
    t2 = []
    for pol in POLICIES:
        for obj in cfg.objectives:
            x = run.mission("paper", 1, obj, pol)
            row = _table_row(x, f"paper_random-1 ({pol})", obj, None)
            t2.append(row)
    for obj in cfg.fk_objectives:
        x = run.mission("paper", 1, obj, "paper", full=True)
        t2.append(_table_row(x, "paper_random-1 (full knowledge)", obj, None))
    return {"table1": t1, "table2": t2}


# ---------------------------------------------------------------------------
# Study 5: receding horizon against full knowledge
# ---------------------------------------------------------------------------


def study_full_knowledge(run: Runner, cfg: Config) -> dict[str, Any]:
    rows = []
    per_field = []
    for obj in cfg.fk_objectives:
        gaps = []
        both = 0
        fk_ok = 0
        for s in _fields(cfg.fk_fields):
            rh = run.mission("paper", s, obj, "paper")
            fk = run.mission("paper", s, obj, "paper", full=True)
            fk_ok += fk.reached
            if not (rh.reached and fk.reached):
                per_field.append({"objective": obj, "seed": s, "rh": rh.status, "fk": fk.status})
                continue
            both += 1
            a, b = rh.metrics[obj], fk.metrics[obj]
            gap = (a - b) / b * 100.0
            gaps.append(gap)
            per_field.append(
                {
                    "objective": obj,
                    "seed": s,
                    "rh": a,
                    "fk": b,
                    "gap_pct": gap,
                    "fk_wall_s": fk.wall_s,
                    "fk_violations": len(fk.violations),
                }
            )
        rows.append(
            {
                "objective": obj,
                "fields": cfg.fk_fields,
                "fk_arrived": fk_ok,
                "compared": both,
                "gap_mean_pct": mean(gaps),
                "gap_median_pct": med(gaps),
                "gap_min_pct": min(gaps, default=None),
                "gap_max_pct": max(gaps, default=None),
                "paper_gap_pct": PAPER_FK_GAP[obj],
            }
        )
    return {"rows": rows, "per_field": per_field}


# ---------------------------------------------------------------------------
# Study 6: Figure 7 (m = 1..6)
# ---------------------------------------------------------------------------


def study_figure7(run: Runner, cfg: Config) -> dict[str, Any]:
    rows = []
    for s in cfg.fig7_seeds:
        for m in cfg.fig7_m:
            x = run.mission("paper", s, "length", "paper", m)
            rows.append(
                {
                    "seed": s,
                    "m": m,
                    "status": x.status,
                    "reached_goal": x.reached,
                    "length_m": x.metrics.get("length"),
                    "mission_wall_s": x.wall_s,
                    "window_ms_p50": med(x.window_ms),
                    "compute_ms_total": sum(x.window_ms),
                    "violations": len(x.violations),
                    "short_last_segment": x.short_last,
                }
            )
    return {"rows": rows}


# ---------------------------------------------------------------------------
# Study 7: OMPL's RRT* (sampling-based reference, polylines)
# ---------------------------------------------------------------------------


def study_ompl(run: Runner, cfg: Config, progress: Progress | None = None) -> dict[str, Any]:
    """OMPL on paper fields 1..``ompl_fields``, its polylines checked by the verifier,
    against the tangent-graph bound and our planner's length-objective missions on the same fields."""
    seeds = _fields(cfg.ompl_fields)
    ocfg = {"planner": cfg.ompl_planner, "time_budget_s": cfg.ompl_time_budget_s}
    if not ompl_baseline.available():
        return {"available": False, "config": ocfg, "fields": seeds, "per_field": [], "summary": None}
    oc = ompl_baseline.OmplConfig(planner=cfg.ompl_planner, time_budget_s=cfg.ompl_time_budget_s)
    ocfg.update({"bounds": list(oc.bounds), "seed": oc.seed, "version": _ompl_version()})
    per_field = []
    for s in seeds:
        doc = scenario("paper", s, "length")
        b = scenario_bound(doc)
        lb = b.length if b.found else float("nan")
        r = ompl_baseline.plan_scenario(doc, oc)
        row: dict[str, Any] = {
            "seed": s,
            "success": r.success,
            "status": r.status,
            "length_m": r.length if r.success else None,
            "bound_m": lb,
            "ratio": (r.length / lb) if r.success and math.isfinite(lb) else None,
            "planning_time_s": r.planning_time_s,
            "first_solution_s": r.first_solution_s,
            "iterations": r.iterations,
            "motion_checks": r.motion_checks,
        }
        if r.success:
            v = ompl_baseline.verify_polyline(r.polyline, doc)
            row.update(
                {
                    "verifier_min_clearance": v["min_clearance"],
                    "violations": v["violations"],
                    "segments": v["segments"],
                    "corners": v["corners"],
                    "max_turn_deg": v["max_turn_deg"],
                    "polyline": r.polyline.tolist(),  # full precision: clearances can be tiny
                }
            )
        for pol in POLICIES:
            x = run.mission("paper", s, "length", pol)
            ok = x.reached and math.isfinite(lb)
            row[f"ours_{pol}_ratio"] = (x.metrics["length"] / lb) if ok else None
        per_field.append(row)
        if progress is not None:
            progress.step(f"ompl paper-{s}")
    solved = [r for r in per_field if r["success"]]
    ratios = [r["ratio"] for r in solved if r["ratio"] is not None]
    compare = {}
    for pol in POLICIES:
        both = [r for r in solved if r["ratio"] is not None and r[f"ours_{pol}_ratio"] is not None]
        compare[pol] = {
            "fields": len(both),
            "ompl_ratio_median": med(r["ratio"] for r in both),
            "ours_ratio_median": med(r[f"ours_{pol}_ratio"] for r in both),
            "ours_shorter": sum(1 for r in both if r[f"ours_{pol}_ratio"] < r["ratio"]),
        }
    summary = {
        "fields": len(per_field),
        "solved": len(solved),
        "success_rate": len(solved) / len(per_field) if per_field else None,
        "paths_with_violations": sum(1 for r in solved if r["violations"]),
        "violations": sum(len(r["violations"]) for r in solved),
        "min_clearance": min((r["verifier_min_clearance"] for r in solved), default=None),
        "ratio_median": med(ratios),
        "ratio_p90": pct(ratios, 90),
        "ratio_max": max(ratios, default=None),
        "planning_time_median_s": med(r["planning_time_s"] for r in per_field),
        "first_solution_median_s": med(r["first_solution_s"] for r in solved),
        "first_solution_max_s": max((r["first_solution_s"] for r in solved), default=None),
        "iterations_median": med(r["iterations"] for r in per_field),
        "paths_with_corners": sum(1 for r in solved if r["corners"] > 0),
        "corners_total": sum(r["corners"] for r in solved),
        "corners_median": med(r["corners"] for r in solved),
        "corners_max": max((r["corners"] for r in solved), default=None),
        "max_turn_deg_median": med(r["max_turn_deg"] for r in solved),
        "compare": compare,
    }
    return {"available": True, "config": ocfg, "fields": seeds, "per_field": per_field, "summary": summary}


def _ompl_version() -> str:
    try:
        from importlib.metadata import version

        return version("ompl")
    except Exception:  # noqa: BLE001 - any failure means "unknown"
        return "n/a"


# ---------------------------------------------------------------------------
# Study 8: guidance (shortest-path cost-to-go) against the paper's straight line
# ---------------------------------------------------------------------------

#: Study 8's modes: paper guidance, shortest-path guidance, and shortest-path guidance with the
#: room-to-hold preference; each comparison is against "paper".
GUIDANCE = ("paper", "shortest_path", "shortest_path+hold", "shortest_path+notail")
#: The metric each objective optimises, as the mission reports it.
OBJECTIVE_METRIC = {"length": "length", "time": "time", "energy": "energy"}


def _guidance_sets(cfg: Config, obj: str) -> list[tuple[str, list[int]]]:
    paper_n = (
        cfg.guidance_paper_fields
        if obj == "length"
        else min(cfg.guidance_paper_fields, cfg.paper_fields_other)
    )
    return [
        ("trap", list(cfg.guidance_traps)),
        ("dense", _fields(cfg.guidance_dense_fields)),
        ("paper", _fields(paper_n)),
    ]


def study_guidance(run: Runner, cfg: Config) -> dict[str, Any]:
    """Both guidance modes on the trap, dense and paper sets, every objective and start policy:
    arrival, violations, latency, and the optimised objective on fields both modes finish."""
    rows, comparisons = [], []
    for obj in cfg.objectives:
        for kind, seeds in _guidance_sets(cfg, obj):
            for pol in POLICIES:
                by_mode = {g: [run.mission(kind, s, obj, pol, guidance=g) for s in seeds] for g in GUIDANCE}
                for g, ms in by_mode.items():
                    row = _success_row(kind, kind, obj, pol, 3, ms)
                    row["guidance"] = g
                    row["reroutes"] = sum(x.reroutes for x in ms)
                    row["failed"] = [x.key[1] for x in ms if not x.reached]
                    rows.append(row)
                metric = OBJECTIVE_METRIC[obj]
                lat = {g: pct([w for x in ms for w in x.window_ms], 50) for g, ms in by_mode.items()}
                for guided in GUIDANCE[1:]:
                    both = [
                        (a.metrics[metric], b.metrics[metric])
                        for a, b in zip(by_mode["paper"], by_mode[guided], strict=True)
                        if a.reached and b.reached
                    ]
                    comparisons.append(
                        {
                            "set": kind,
                            "objective": obj,
                            "policy": pol,
                            "guided": guided,
                            "fields": len(seeds),
                            "arrived_paper": sum(x.reached for x in by_mode["paper"]),
                            "arrived_guided": sum(x.reached for x in by_mode[guided]),
                            "both_arrived": len(both),
                            "objective_mean_paper": mean(a for a, _ in both),
                            "objective_mean_guided": mean(b for _, b in both),
                            "objective_ratio_mean": mean(b / a for a, b in both if a > 0),
                            "objective_ratio_median": med(b / a for a, b in both if a > 0),
                            "window_p50_paper_ms": lat["paper"],
                            "window_p50_guided_ms": lat[guided],
                            "window_p50_ratio": (
                                lat[guided] / lat["paper"]
                                if lat["paper"] and lat[guided] is not None
                                else None
                            ),
                        }
                    )
    return {"rows": rows, "comparisons": comparisons}


def planned_units(cfg: Config) -> int:
    """How many progress steps a run takes (missions plus baseline runs)."""
    keys: set[tuple[Any, ...]] = set()
    for kind in ("paper", "dense"):
        for obj in cfg.objectives:
            if kind == "paper":
                n = cfg.paper_fields if obj == "length" else cfg.paper_fields_other
            else:
                n = cfg.dense_fields
            for pol in POLICIES:
                keys.update((kind, s, obj, pol, 3, False) for s in _fields(n))
    for pol in POLICIES:
        keys.update(("paper", s, "length", pol, 4, False) for s in _fields(cfg.m4_fields))
        keys.update(
            ("paper", s, "length", pol, 3, False, PAPER_MODEL_GUIDANCE) for s in _fields(cfg.slsqp_fields)
        )
        keys.update(("paper", 1, o, pol, 3, False) for o in cfg.objectives)
    for seed in (0, 1):
        keys.update(
            ("figure10", seed, o, "paper", 3, False, PAPER_MODEL_GUIDANCE) for o in cfg.table1_objectives
        )
    for o in cfg.fk_objectives:
        keys.add(("paper", 1, o, "paper", 3, True))
        for s in _fields(cfg.fk_fields):
            keys.add(("paper", s, o, "paper", 3, False))
            keys.add(("paper", s, o, "paper", 3, True))
    for s in cfg.fig7_seeds:
        keys.update(("paper", s, "length", "paper", m, False) for m in cfg.fig7_m)
    for pol in POLICIES:  # study 7 compares with these (already counted when ompl_fields <= paper_fields)
        keys.update(("paper", s, "length", pol, 3, False) for s in _fields(cfg.ompl_fields))
    for obj in cfg.objectives:
        for kind, seeds in _guidance_sets(cfg, obj):
            for pol in POLICIES:
                keys.update((kind, s, obj, pol, 3, False, g) for s in seeds for g in GUIDANCE)
    from bench import study_safety  # imports this module: not at the top

    keys |= study_safety.keys(cfg)
    ompl_units = cfg.ompl_fields if ompl_baseline.available() else 0
    keys = {k if len(k) == 7 else (*k, DEFAULT_GUIDANCE) for k in keys}
    return len(keys) + cfg.slsqp_fields + cfg.slsqp_rescued_fields + ompl_units
