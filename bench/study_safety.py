"""Study 9: safety per mission (issue 17), the planner at its defaults against the planner as
it was before backups, on the same fields in the same run.

*Before* is the suffix ``+before`` of a guidance mode (see `studies_core.scenario`): no
backups, the paper's mean-speed limits and a viability tail of one segment. Each mission's
flown path (and the backup it ends on) is re-checked by the independent verifier.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

from bench import studies_core as sc

#: The guidance suffix of the planner before issue 17.
BEFORE = "before"
BEFORE_GUIDANCE = f"{sc.DEFAULT_GUIDANCE}+{BEFORE}"
DEFAULT_POLICY: str = sc.uavplan.defaults()["start_policy"]

#: The objective each mission reports, by objective name.
UNIT = {"length": "m", "time": "s", "energy": "J"}


def sets(cfg: sc.Config, objective: str) -> list[tuple[str, list[int]]]:
    """The fields of the study: paper fields (as many as study 1), dense fields and the traps."""
    n = cfg.paper_fields if objective == "length" else cfg.paper_fields_other
    return [
        ("paper", sc._fields(n)),
        ("dense", sc._fields(cfg.dense_fields)),
        ("trap", list(cfg.guidance_traps)),
    ]


def keys(cfg: sc.Config) -> set[tuple[Any, ...]]:
    """The missions the study plans, as `planned_units` counts them."""
    out: set[tuple[Any, ...]] = set()
    for obj in cfg.objectives:
        for kind, seeds in sets(cfg, obj):
            for g in (sc.DEFAULT_GUIDANCE, BEFORE_GUIDANCE):
                out.update((kind, s, obj, DEFAULT_POLICY, 3, False, g) for s in seeds)
    return out


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def _side(ms: list[sc.Mission], objective: str) -> dict[str, Any]:
    """What one planner did on one set."""
    outcomes = Counter(o for x in ms for o in x.window_outcomes)
    windows = sum(len(x.window_outcomes) for x in ms)
    solves = [s for x in ms for s in x.window_solves]
    latencies = [w for x in ms for w in x.window_ms]
    return {
        "missions": len(ms),
        "statuses": dict(Counter(x.status for x in ms)),
        "arrived": sum(x.reached for x in ms),
        "violations": sum(bool(x.violations) for x in ms),
        "windows": windows,
        "window_outcomes": dict(outcomes),
        "held_missions": sum("held" in x.window_outcomes for x in ms),
        "holding_reasons": sorted({x.reason or "" for x in ms if x.status == "holding"}),
        "objective_mean_arrived": sc.mean(x.metrics[objective] for x in ms if x.reached),
        "solves_per_window": sum(solves) / len(solves) if solves else None,
        "window_p50_ms": sc.pct(latencies, 50),
        "window_p99_ms": sc.pct(latencies, 99),
    }


def _row(kind: str, obj: str, now: list[sc.Mission], before: list[sc.Mission]) -> dict[str, Any]:
    both = [(a, b) for a, b in zip(now, before, strict=True) if a.reached and b.reached]
    per_field = [a.metrics[obj] / b.metrics[obj] for a, b in both if b.metrics[obj] > 0]
    row = {"set": kind, "objective": obj, "now": _side(now, obj), "before": _side(before, obj)}
    row["both_arrived"] = len(both)
    row["objective_ratio_mean"] = _ratio(
        sc.mean(a.metrics[obj] for a, _ in both), sc.mean(b.metrics[obj] for _, b in both)
    )
    row["objective_ratio_per_field_median"] = sc.med(per_field)
    row["window_p50_ratio"] = _ratio(row["now"]["window_p50_ms"], row["before"]["window_p50_ms"])
    return row


def study_safety(run: sc.Runner, cfg: sc.Config) -> dict[str, Any]:
    rows = []
    for obj in cfg.objectives:
        for kind, seeds in sets(cfg, obj):
            now = [run.mission(kind, s, obj, DEFAULT_POLICY) for s in seeds]
            before = [run.mission(kind, s, obj, DEFAULT_POLICY, guidance=BEFORE_GUIDANCE) for s in seeds]
            rows.append(_row(kind, obj, now, before))
    return {"policy": DEFAULT_POLICY, "rows": rows}


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "n/a" if x is None else format(x, spec)


def _pair(now: dict[str, Any], before: dict[str, Any], key: str, spec: str) -> str:
    return f"{_fmt(now[key], spec)} / {_fmt(before[key], spec)}"


def _statuses(side: dict[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(side["statuses"].items()))


def section(
    res: dict[str, Any], a: Callable[[str], None], table: Callable[[list[str], list[list[Any]]], str]
) -> None:
    """The study's markdown, its tables drawn by `table`."""
    s9 = res["studies"].get("safety")
    if not s9:
        return
    a("## 9. Safety per mission: backups, against the planner before them")
    a("")
    a(
        "*Now* is the planner at its defaults: every receding plan carries a verified backup "
        "(a way into a closed holding pattern inside the sensed disk), a mission flies only "
        "backed plans, and the flight envelope holds at every instant. *Before* is the same "
        "planner with backups off, the paper's mean-speed limits and a viability tail of one "
        f"segment (issue 17's starting point). Start policy `{s9['policy']}` (the default) for both, "
        "on the same fields in the same run. *Flew on* counts windows that found no new plan and "
        "flew the commitment's next segment (the rest of the previous plan or its backup's "
        "transition); *held* counts windows that flew a lap of the holding pattern. *Violations* "
        "are missions whose flown path fails the independent verifier."
    )
    a("")
    header = [
        "set",
        "objective",
        "missions",
        "end statuses now",
        "end statuses before",
        "violations now / before",
        "windows now",
        "flew on",
        "held",
        "missions that held",
    ]
    rows = []
    for r in s9["rows"]:
        now, before = r["now"], r["before"]
        wo = now["window_outcomes"]
        rows.append(
            [
                r["set"],
                r["objective"],
                now["missions"],
                _statuses(now),
                _statuses(before),
                f"{now['violations']} / {before['violations']}",
                now["windows"],
                wo.get("flew_previous_plan", 0),
                wo.get("held", 0),
                now["held_missions"],
            ]
        )
    a(table(header, rows))
    a("")
    a(
        "Cost, on the missions both arrive: the mean objective now over the mean before, the "
        "median of the per-field ratios, solves per window, and the median window time now over "
        "before (a ratio measured in the same run; the absolute figures depend on the machine's load)."
    )
    a("")
    header = [
        "set",
        "objective",
        "both arrived",
        "mean objective now / before",
        "per-field median ratio",
        "solves per window now / before",
        "window p50 ms now / before",
        "p50 ratio",
        "window p99 ms now / before",
    ]
    rows = []
    for r in s9["rows"]:
        now, before = r["now"], r["before"]
        rows.append(
            [
                r["set"],
                r["objective"],
                r["both_arrived"],
                _pair(now, before, "objective_mean_arrived", ".2f")
                + f" {UNIT[r['objective']]} ({_fmt(r['objective_ratio_mean'])})",
                _fmt(r["objective_ratio_per_field_median"]),
                f"{_fmt(now['solves_per_window'], '.1f')} / {_fmt(before['solves_per_window'], '.1f')}",
                f"{_fmt(now['window_p50_ms'], '.2f')} / {_fmt(before['window_p50_ms'], '.2f')}",
                _fmt(r["window_p50_ratio"], ".2f"),
                f"{_fmt(now['window_p99_ms'], '.1f')} / {_fmt(before['window_p99_ms'], '.1f')}",
            ]
        )
    a(table(header, rows))
    a("")
    reasons = sorted({h for r in s9["rows"] for h in r["now"]["holding_reasons"]})
    if reasons:
        a("Reasons given by missions that ended holding:")
        a("")
        for h in reasons:
            a(f"- {h}")
        a("")
