"""Per-window speed with and without the solve budget, and where a window's time goes.

Runs the core's ``safety`` example (``crates/planner/examples/safety.rs``) on one core
(``taskset``), once with the solve budget out of the way (``solve_budget`` 10 000, the planner
before the budget) and once at the default, on the same held-out fields in the same run. Each
flown path and the backup it ends on is re-checked exactly by that example against every
obstacle of its mission. With ``--profile`` it also samples the default run with ``perf`` and
tabulates the hottest functions. With ``--baseline REV`` it also builds the same example at git
revision REV (in a temporary worktree) and runs it at its default budget beside this one, set by
set, so the before/after ratios share the machine's load. With ``--slsqp N`` it also flies the
faithful SLSQP re-implementation of the paper (``bench.slsqp_baseline``) and this planner on N
held-out paper fields in one process on one core, window by window. Writes ``docs/speed.md``:

    python -m bench.speed --markdown docs/speed.md --profile --baseline REV --slsqp 5
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import uavplan

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "target" / "release" / "examples" / "safety"
#: The planner before the budget: no window runs out of solves.
UNBOUNDED = 10_000
#: The issue's per-window bar, ms.
BAR = {"p50": 0.5, "p99": 5.0, "max": 20.0}
#: The first held-out paper field of the SLSQP comparison.
SLSQP_FIRST = 60001
#: Held-out sets (never tuned on), as the example names them.
SETS = [("paper", 100, 60001), ("dense", 20, 61001), ("narrow", 0, 0), ("traps", 0, 0)]


def build() -> None:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--example", "safety"], cwd=ROOT, check=True)


def pinned(cmd: list[str]) -> list[str]:
    """``cmd`` on one core when taskset is there (the bar is per core)."""
    return ["taskset", "-c", "0", *cmd] if shutil.which("taskset") else cmd


def build_baseline(rev: str, into: Path) -> Path:
    """The ``safety`` example as of git revision ``rev``, built in a worktree under ``into``."""
    tree = into / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(tree), rev], cwd=ROOT, check=True)
    env = {**os.environ, "CARGO_TARGET_DIR": str(into / "target")}
    build_cmd = ["cargo", "build", "--release", "--quiet", "--example", "safety"]
    subprocess.run(build_cmd, cwd=tree, env=env, check=True)
    return into / "target" / "release" / "examples" / "safety"


def run_set(
    name: str, count: int, first: int, budget: int | None, example: Path = EXAMPLE
) -> list[dict[str, Any]]:
    """The example's records on one set; ``budget`` None keeps the example's own default."""
    env = {**os.environ, "SAFETY_JSON": "1"}
    if budget is not None:
        env["SAFETY_BUDGET"] = str(budget)
    args = [str(example), name] + ([str(count), str(first)] if count else [])
    out = subprocess.run(pinned(args), env=env, capture_output=True, text=True, check=True).stdout
    return [json.loads(line[5:]) for line in out.splitlines() if line.startswith("JSON ")]


def profile(count: int, first: int) -> list[tuple[float, str]]:
    """The hottest functions of the default planner on ``count`` paper fields (self time)."""
    with tempfile.TemporaryDirectory() as tmp:
        data = f"{tmp}/perf.data"
        env = {**os.environ, "SAFETY_OBJ": "length"}
        record = [
            "perf",
            "record",
            "-F",
            "2000",
            "-o",
            data,
            "--",
            str(EXAMPLE),
            "paper",
            str(count),
            str(first),
        ]
        subprocess.run(pinned(record), env=env, capture_output=True, check=True)
        report = subprocess.run(
            ["perf", "report", "-i", data, "--no-children", "--sort", "symbol", "--stdio"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    rows = []
    for line in report.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0].endswith("%") and parts[1] == "[.]":
            rows.append((float(parts[0][:-1]), " ".join(p for p in parts[2:] if p != "-")))
    return rows


def slsqp_side_by_side(count: int, first: int) -> dict[str, list[float]]:
    """Window wall times, ms, of the faithful SLSQP baseline and of this planner (at its defaults,
    and with the paper's flight model that the baseline flies) on the same paper fields, length
    objective, alternating field by field in this process, pinned to one core."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from bench.slsqp_baseline import BaselineConfig
    from bench.slsqp_baseline import plan_mission as slsqp_plan_mission
    from bench.studies_core import PAPER_MODEL_GUIDANCE, scenario

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    times: dict[str, list[float]] = {
        "SLSQP, the paper's method": [],
        "uavplan, defaults": [],
        "uavplan, paper model": [],
    }
    for seed in range(first, first + count):
        # This planner at its default start policy (the first feasible start), as the service runs.
        policy = uavplan.defaults()["start_policy"]
        paper_doc = scenario("paper", seed, "length", policy, guidance=PAPER_MODEL_GUIDANCE)
        baseline = slsqp_plan_mission(paper_doc, BaselineConfig())
        times["SLSQP, the paper's method"] += [w["wall_time_s"] * 1e3 for w in baseline["windows"]]
        for label, doc in (
            ("uavplan, defaults", scenario("paper", seed, "length", policy)),
            ("uavplan, paper model", paper_doc),
        ):
            times[label] += [w["wall_time_ms"] for w in uavplan.plan_mission(doc).to_dict()["windows"]]
    return times


def slsqp_lines(times: dict[str, list[float]], first: int, count: int) -> list[str]:
    def q(v: list[float], p: float) -> float:
        v = sorted(v)
        return v[int((len(v) - 1) * p)]

    base = statistics.median(times["SLSQP, the paper's method"])
    out = [
        "",
        "## Against the faithful SLSQP baseline, side by side",
        "",
        f"Paper fields {first}–{first + count - 1}, length objective, every window of each mission, the "
        "baseline and this planner alternating field by field in one process on one core. The baseline "
        "is `bench/slsqp_baseline.py` (SLSQP with analytic gradients, the paper's three starts, 21 samples "
        "per segment); it flies the paper's flight model (mean speeds per segment, no backups), which the "
        "last row gives this planner too. A window's time is its wall time in the core (this planner) or "
        "in the Python solve (the baseline). *ratio* is the baseline's median over the row's.",
        "",
        "| planner | windows | p50 ms | p99 ms | max ms | ratio of medians |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for label, v in times.items():
        med = statistics.median(v)
        out.append(
            f"| {label} | {len(v)} | {med:.2f} | {q(v, 0.99):.2f} | {max(v):.2f} | {base / med:.0f}× |"
        )
    return out


def area(symbol: str) -> str:
    """Which part of the planner a function belongs to."""
    if symbol.startswith(("clarabel::qdldl", "amd::")) or "QDLDL" in symbol or "LDL" in symbol:
        return "Clarabel: sparse LDL (ordering, factorisation, solves)"
    if "clarabel" in symbol:
        return "Clarabel: cones, residuals, steps"
    if symbol.startswith("planner::"):
        return "planner: models, exact checks, guide, backups"
    return "allocation, copies, maths library"


def bucket(n: int) -> str:
    """Doubling buckets of a window's solve count; 0 is a window that kept its warm start."""
    if n == 0:
        return "0"
    hi = 1 << (n - 1).bit_length()
    return str(hi) if hi <= 2 else f"{hi // 2 + 1}–{hi}"


def markdown(
    runs: list[dict[str, Any]],
    prof: list[tuple[float, str]],
    args: argparse.Namespace,
    baseline: list[dict[str, Any]] | None = None,
    slsqp: dict[str, list[float]] | None = None,
) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    default = uavplan.defaults()["solve_budget"]
    command = (
        "python -m bench.speed --markdown docs/speed.md"
        + (" --profile" if prof else "")
        + (f" --baseline {args.baseline}" if baseline else "")
        + (f" --slsqp {args.slsqp}" if slsqp else "")
    )
    lines = [
        "# Window speed and the solve budget",
        "",
        f"Generated by `{command}` — do not edit by hand.",
        "",
        f"Machine: {os.cpu_count()} CPUs ({platform.platform()}), shared; every run pinned to one core. "
        f"git {commit.stdout.strip() or 'n/a'}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        "Each row is `crates/planner/examples/safety.rs` on held-out fields (paper 60001–60100, dense "
        "61001–61020, the narrow dead ends and the trap set), one mission at a time, the budget "
        f"{UNBOUNDED} (the planner before the budget: no window runs out) against the default "
        f"{default}, in the same run. A window's time is the core's wall time for it. *violations* "
        "counts flown paths, with the backup each ends on, that fail the exact check against every "
        "obstacle of the mission. The first window of a mission has no plan to fall back on, so no "
        "budget binds it: *later max* is the slowest window after the first, the ones the budget "
        "bounds.",
        "",
        "| set | objective | solve budget | arrived | other ends | violations | windows | flew on / held "
        "| p50 ms | p99 ms | p99.9 ms | max ms | later max ms | solves / window | mean objective (arrived) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        st = dict(r["statuses"])
        arrived = st.pop("ReachedGoal", 0)
        w = r["window_ms"]
        lines.append(
            f"| {r['set']} | {r['objective']} | {r['solve_budget']} | {arrived}/{r['missions']} | "
            f"{st or '–'} | {r['violations']} | {r['windows']} | {r['flew_on']} / {r['held']} | "
            f"{w['p50']:.2f} | {w['p99']:.2f} | {w['p999']:.2f} | {w['max']:.2f} | "
            f"{r['later_window_ms']['max']:.2f} | "
            f"{sum(r['solves']) / r['windows']:.1f} | {r['objective_sum_arrived'] / max(arrived, 1):.2f} |"
        )
    lines += bar_lines(runs, default)
    lines += median_window_lines(runs, default)
    if baseline:
        lines += baseline_lines(runs, baseline, args.baseline, default)
    if slsqp:
        lines += slsqp_lines(slsqp, SLSQP_FIRST, args.slsqp)
    lines += histogram_lines(runs)
    if prof:
        lines += profile_lines(prof, args)
    return "\n".join(lines) + "\n"


def bar_lines(runs: list[dict[str, Any]], default: int) -> list[str]:
    """The issue's per-window bar on the paper fields at the default budget, met or not."""
    out = ["", "## The per-window bar (paper fields, default budget)", ""]
    for r in (r for r in runs if r["set"] == "paper" and r["solve_budget"] == default):
        verdicts = [
            f"{k} {r['window_ms'][k]:.2f} ms (bar {v:g}: {'met' if r['window_ms'][k] <= v else 'not met'})"
            for k, v in BAR.items()
        ]
        out.append(f"- {r['objective']}: " + ", ".join(verdicts))
    return out


def median_window_lines(runs: list[dict[str, Any]], default: int) -> list[str]:
    """What the median window is made of on the paper fields at the default budget: how many
    windows solve nothing or one subproblem, and of a one-solve window's time, Clarabel's own."""
    out = [
        "",
        "## The median window and Clarabel (paper fields, default budget)",
        "",
        "*Clarabel* is Clarabel's own timer over a window's solves (its setup included); the rest of a "
        "window is the planner's: guesses, linearisation, exact checks and backups.",
        "",
        "| objective | windows with 0 solves | with 1 solve | median window's solves "
        "| 1-solve window p50 ms | its Clarabel p50 ms | Clarabel share (p50) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in (r for r in runs if r["set"] == "paper" and r["solve_budget"] == default):
        solves, ms, clarabel = r["solves"], r.get("each_window_ms"), r.get("each_solver_ms")
        if not ms or not clarabel:
            continue
        one = [(w, c) for n, w, c in zip(solves, ms, clarabel, strict=True) if n == 1]
        p50 = statistics.median(w for w, _ in one)
        c50 = statistics.median(c for _, c in one)
        share = statistics.median(c / w for w, c in one if w > 0)
        out.append(
            f"| {r['objective']} | {solves.count(0) / len(solves):.0%} | {solves.count(1) / len(solves):.0%} "
            f"| {statistics.median_low(solves)} | {p50:.2f} | {c50:.2f} | {share:.0%} |"
        )
    return out


def baseline_lines(
    runs: list[dict[str, Any]], baseline: list[dict[str, Any]], rev: str, default: int
) -> list[str]:
    """This planner at its default budget against the baseline revision at its own, set by set."""
    out = [
        "",
        f"## Against `{rev}`, in the same run",
        "",
        f"The `safety` example built at `{rev}` ran at its own default budget on the same fields, each "
        "set just before this planner's default run, on the same core. A ratio is this planner's figure "
        "over the baseline's.",
        "",
        "| set | objective | arrived, before → now | violations, before → now "
        "| solves / window, before → now | p50 ms, before → now (ratio) "
        "| p99 ms, before → now (ratio) | max ms, before → now (ratio) "
        "| mean objective (arrived), before → now |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    now = {(r["set"], r["objective"]): r for r in runs if r["solve_budget"] == default}
    for b in baseline:
        r = now.get((b["set"], b["objective"]))
        if r is None:
            continue

        def cell(k: str, b: dict[str, Any] = b, r: dict[str, Any] = r) -> str:
            was, new = b["window_ms"][k], r["window_ms"][k]
            return f"{was:.2f} → {new:.2f} ({new / was:.2f})"

        arrived = [x["statuses"].get("ReachedGoal", 0) for x in (b, r)]
        solves = [sum(x["solves"]) / x["windows"] for x in (b, r)]
        mean = [x["objective_sum_arrived"] / max(a, 1) for x, a in zip((b, r), arrived, strict=True)]
        out.append(
            f"| {r['set']} | {r['objective']} | {arrived[0]} → {arrived[1]} of {r['missions']} | "
            f"{b['violations']} → {r['violations']} | {solves[0]:.1f} → {solves[1]:.1f} | "
            f"{cell('p50')} | {cell('p99')} | {cell('max')} | {mean[0]:.2f} → {mean[1]:.2f} |"
        )
    return out


def histogram_lines(runs: list[dict[str, Any]]) -> list[str]:
    """Windows by solve count, in doubling buckets, per run."""
    keys = sorted({bucket(n) for r in runs for n in r["solves"]}, key=lambda k: int(k.split("–")[0]))
    out = [
        "",
        "## Solves per window",
        "",
        "Windows by the number of convex subproblems they solved, all objectives together.",
        "",
        "| set | solve budget | " + " | ".join(keys) + " |",
        "| --- | --- | " + " | ".join("---" for _ in keys) + " |",
    ]
    merged: dict[tuple[str, int], Counter[str]] = {}
    for r in runs:
        merged.setdefault((r["set"], r["solve_budget"]), Counter()).update(bucket(n) for n in r["solves"])
    for (name, budget), hist in merged.items():
        out.append(f"| {name} | {budget} | " + " | ".join(str(hist.get(k, 0)) for k in keys) + " |")
    return out


def profile_lines(prof: list[tuple[float, str]], args: argparse.Namespace) -> list[str]:
    by_area: dict[str, float] = {}
    for share, symbol in prof:
        by_area[area(symbol)] = by_area.get(area(symbol), 0.0) + share
    out = [
        "",
        "## Where a window's time goes",
        "",
        f"`perf record` (self time, 2 kHz) of the default planner on paper fields "
        f"{args.profile_first}–{args.profile_first + args.profile_count - 1}, length objective.",
        "",
        "| part | share of samples |",
        "| --- | --- |",
        *(f"| {name} | {share:.1f}% |" for name, share in sorted(by_area.items(), key=lambda kv: -kv[1])),
        "",
        "| function | share |",
        "| --- | --- |",
        *(f"| `{symbol[:90]}` | {share:.1f}% |" for share, symbol in prof[:15]),
    ]
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--markdown", default=None, help="write the report here (e.g. docs/speed.md)")
    p.add_argument("--json", default=None, help="also write the raw records here")
    p.add_argument("--profile", action="store_true", help="also sample the default planner with perf")
    p.add_argument("--profile-count", type=int, default=30)
    p.add_argument("--profile-first", type=int, default=60001)
    p.add_argument("--baseline", default=None, help="also run the example as of this git revision, beside")
    p.add_argument(
        "--slsqp", type=int, default=0, help="also fly the SLSQP baseline on this many paper fields"
    )
    args = p.parse_args(argv)
    build()
    default = uavplan.defaults()["solve_budget"]
    with tempfile.TemporaryDirectory() as tmp:
        before = build_baseline(args.baseline, Path(tmp)) if args.baseline else None
        runs, baseline = [], []
        try:
            for name, count, first in SETS:
                runs += run_set(name, count, first, UNBOUNDED)
                if before:
                    baseline += run_set(name, count, first, None, before)
                runs += run_set(name, count, first, default)
        finally:
            if before:
                subprocess.run(["git", "worktree", "remove", "--force", f"{tmp}/tree"], cwd=ROOT, check=False)
    prof = profile(args.profile_count, args.profile_first) if args.profile and shutil.which("perf") else []
    slsqp = slsqp_side_by_side(args.slsqp, SLSQP_FIRST) if args.slsqp else None
    text = markdown(runs, prof, args, baseline or None, slsqp)
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text)
    if args.json:
        Path(args.json).write_text(json.dumps(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
