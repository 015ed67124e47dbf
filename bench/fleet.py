"""Fleet benchmark (issue 18): fleets of 8 to 100 aircraft flown together, deconflicted.

    python -m bench.fleet --markdown docs/fleet.md --json docs/fleet.json

Two kinds of fleet, each on seeds that the fleet code was never tuned on (the tests use seeds 1 to
3 and swaps of 8, 16 and 32 on fixed circles; this uses seeds from ``--first-seed``, default 1001):

* **swap**: N aircraft on a circle, each flying to the opposite point, the circle jittered by the
  seed (radius and phase), so that the straight paths all meet in the middle;
* **crossing**: N aircraft between random points of a square of tiled paper random fields (one
  seeded field per 100 m tile, about 42 static circles each), each trip at least half the square's
  side, its ends at least 10 m from every circle, and one that the aircraft flies to its goal when
  planned alone (drawn again otherwise: the fleet is to test deconfliction, not the field's traps).

For each fleet it reports arrival, the least separation (by the independent pairwise verifier,
:mod:`bench.fleet_verifier`, backups included), obstacle and limit violations (by
:mod:`bench.verifier`), the fleet step's wall time (median, 90th percentile and maximum, one
core: the fleet is planned on one thread), and how many pairs would have lost separation had each
aircraft been planned alone (``uavplan.plan_mission``, the same scenario, no deconfliction).

It also flies paper fields with movers whose keep-out radius grows, and counts the segments that come
inside a grown radius, planned with the growth and planned as if the radii did not grow.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import uavplan

from bench.fleet_verifier import growing_clearance, verify_fleet
from bench.verifier import verify_path

SEPARATION = 10.0
DT = 1.0


def swap(n: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    radius = max(100.0, 30.0 * n / (2 * math.pi)) * rng.uniform(1.0, 1.2)
    phase = rng.uniform(0, 2 * math.pi)
    aircraft = []
    for i in range(n):
        a = phase + 2 * math.pi * i / n
        p = [radius * math.cos(a), radius * math.sin(a)]
        aircraft.append({"id": f"s{i}", "start": p, "goal": [-p[0], -p[1]]})
    return {"name": f"swap-{n}-{seed}", "aircraft": aircraft}


def tiled_field(side_tiles: int, seed: int) -> list[dict[str, Any]]:
    obstacles = []
    for i in range(side_tiles):
        for j in range(side_tiles):
            tile = uavplan._core.scenario("paper", seed * 1000 + i * side_tiles + j)
            for o in tile["static_obstacles"]:
                obstacles.append(
                    {"center": [o["center"][0] + 100 * i, o["center"][1] + 100 * j], "radius": o["radius"]}
                )
    return obstacles


def clear_point(
    rng: np.random.Generator, side: float, statics: list[dict[str, Any]], taken: list[Any]
) -> list[float]:
    centres = np.array([o["center"] for o in statics]) if statics else np.zeros((0, 2))
    radii = np.array([o["radius"] for o in statics]) if statics else np.zeros(0)
    while True:
        p = rng.uniform(0, side, 2)
        if len(centres) and np.any(np.linalg.norm(centres - p, axis=1) - radii < 3.0):
            continue
        if any(math.dist(p, q) < 2 * SEPARATION for q in taken):
            continue
        return [float(p[0]), float(p[1])]


def reachable_alone(start: list[float], goal: list[float], statics: list[dict[str, Any]]) -> bool:
    doc = {"start": start, "goal": goal, "static_obstacles": statics}
    return bool(uavplan.plan_mission(doc).to_dict()["status"] == "reached_goal")


def crossing(n: int, seed: int) -> dict[str, Any]:
    """Trips that a single aircraft flies alone (drawn again until it does): a fleet scenario tests
    deconfliction, not a field's dead ends."""
    rng = np.random.default_rng(seed)
    tiles = max(1, math.ceil(math.sqrt(n / 4)))
    side = 100.0 * tiles
    statics = tiled_field(tiles, seed)
    starts: list[list[float]] = []
    goals: list[list[float]] = []
    while len(starts) < n:
        s = clear_point(rng, side, statics, starts)
        g = clear_point(rng, side, statics, goals)
        if math.dist(s, g) >= side / 2 and reachable_alone(s, g, statics):
            starts.append(s)
            goals.append(g)
    aircraft = [
        {"id": f"c{i}", "start": s, "goal": g} for i, (s, g) in enumerate(zip(starts, goals, strict=True))
    ]
    return {"name": f"crossing-{n}-{seed}", "aircraft": aircraft, "static_obstacles": statics}


def violations(doc: dict[str, Any], answer: dict[str, Any]) -> tuple[int, int]:
    """Obstacle and limit violations of every aircraft's path and backup, by the independent
    verifier, and apart from them the arrivals that end with the documented short last segment
    (shorter and slower than ``min_length`` allows, when the goal is nearer than that and no
    full-length arrival exists): only those two messages, only on an arrival's last segment."""
    bad, short = 0, 0
    lmin = float((doc.get("limits") or {}).get("min_length", 10.0))
    for a, spec in zip(answer["aircraft"], doc["aircraft"], strict=True):
        chain = a["segments"] + a["backup"]
        if not chain:
            continue
        arrived = a["status"] == "reached_goal"
        report = verify_path(
            [s["control_points"] for s in chain],
            [s["start_time"] for s in chain],
            static_obstacles=doc.get("static_obstacles", []),
            start=spec["start"],
            goal=spec["goal"] if arrived else None,
            check_goal=arrived,
            check_start_time=False,
            check_speeds=True,
        )
        last = f"segment {len(chain) - 1} "
        fallback = arrived and report.segment_lengths[-1] < lmin
        exempt = [
            v
            for v in report.violations
            if fallback and v.startswith(last) and ("arc length" in v or "slows to" in v)
        ]
        short += bool(exempt)
        bad += len(report.violations) - len(exempt)
    return bad, short


def alone_conflicts(doc: dict[str, Any]) -> tuple[int, float]:
    """Pairs that lose separation when each aircraft is planned alone, and their least distance."""
    answers = []
    for a in doc["aircraft"]:
        scenario = {
            "start": a["start"],
            "goal": a["goal"],
            "static_obstacles": doc.get("static_obstacles", []),
        }
        r = uavplan.plan_mission(scenario).to_dict()
        answers.append(
            {"id": a["id"], "segments": r["segments"], "backup": r["backup"], "backup_lap": r["backup_lap"]}
        )
    verdict = verify_fleet(answers, SEPARATION, DT)
    return len(verdict.losses), verdict.min_separation


def growing_movers(seed: int) -> list[dict[str, Any]]:
    """Three movers crossing the paper field's diagonal, their radii growing 0.2 to 0.6 m/s."""
    rng = np.random.default_rng(seed)
    movers = []
    for _ in range(3):
        s = rng.uniform(20, 80)
        heading = rng.uniform(0, 2 * math.pi)
        speed = rng.uniform(2, 6)
        v = [speed * math.cos(heading), speed * math.sin(heading)]
        when = s / 12.0  # about when the aircraft passes (s, s) on the diagonal
        centre = [s - v[0] * when, s - v[1] * when]
        movers.append(
            {
                "center": centre,
                "radius": float(rng.uniform(2, 4)),
                "velocity": v,
                "radius_growth": float(rng.uniform(0.2, 0.6)),
            }
        )
    return movers


def incursions(result: dict[str, Any], movers: list[dict[str, Any]]) -> int:
    """Segments (flown and left committed to) that come inside some mover's grown radius."""
    bad = 0
    for s in result["segments"] + result["backup"]:
        dt = s["end_time"] - s["start_time"]
        for m in movers:
            gap = growing_clearance(
                s["control_points"],
                s["start_time"],
                dt,
                m["center"],
                m["velocity"],
                m["radius"],
                m["radius_growth"],
            )
            bad += gap < -1e-9
    return bad


def growth_study(first_seed: int, count: int) -> dict[str, Any]:
    """Paper fields with growing movers: incursions into the grown radii, planned with the growth and
    planned as if the radii did not grow (the same fields, verified against the grown radii)."""
    rows = {
        "missions": 0,
        "arrived": 0,
        "incursions": 0,
        "ignoring_growth_incursions": 0,
        "ignoring_growth_missions": 0,
    }
    for seed in range(first_seed, first_seed + count):
        field = uavplan._core.scenario("paper", seed)
        movers = growing_movers(seed)
        doc = {"start": field["start"], "goal": field["goal"], "static_obstacles": field["static_obstacles"]}
        with_growth = uavplan.plan_mission({**doc, "dynamic_obstacles": movers}).to_dict()
        without = uavplan.plan_mission(
            {**doc, "dynamic_obstacles": [{**m, "radius_growth": 0.0} for m in movers]}
        ).to_dict()
        rows["missions"] += 1
        rows["arrived"] += with_growth["status"] == "reached_goal"
        rows["incursions"] += incursions(with_growth, movers)
        bad = incursions(without, movers)
        rows["ignoring_growth_incursions"] += bad
        rows["ignoring_growth_missions"] += bad > 0
    return rows


def run_one(doc: dict[str, Any]) -> dict[str, Any]:
    began = time.perf_counter()
    answer = uavplan.plan_fleet_mission(doc)
    wall = time.perf_counter() - began
    verdict = verify_fleet(answer["aircraft"], SEPARATION, DT, extra_periods=1)
    steps = np.array([s["wall_time_ms"] for s in answer["steps"]])
    conflicts, alone_min = alone_conflicts(doc)
    bad, short_last = violations(doc, answer)
    return {
        "name": doc["name"],
        "aircraft": len(doc["aircraft"]),
        "arrived": sum(a["status"] == "reached_goal" for a in answer["aircraft"]),
        "statuses": sorted({a["status"] for a in answer["aircraft"]}),
        "separation_losses": len(verdict.losses),
        "min_separation": verdict.min_separation,
        "violations": bad,
        "short_last_arrivals": short_last,
        "steps": len(steps),
        "step_ms_p50": float(np.median(steps)),
        "step_ms_p90": float(np.percentile(steps, 90)),
        "step_ms_max": float(steps.max()),
        "per_aircraft_window_ms_p50": float(
            np.median(steps / np.array([s["active"] for s in answer["steps"]]))
        ),
        "alone_conflicts": conflicts,
        "alone_min_separation": alone_min,
        "wall_s": wall,
    }


def render(res: dict[str, Any]) -> str:
    rows = res["fleets"]
    lines = [
        "# Fleet benchmark",
        "",
        f"Written by `{res['command']}` "
        f"on {res['machine']} ({res['date']}); seeds from {res['first_seed']}, never tuned on. "
        "Step times are wall-clock on one core of a shared 2-core machine; the separation and "
        "violations are by the independent verifiers (`bench/fleet_verifier.py`, `bench/verifier.py`), "
        "backups included; an arrival that ends with the documented short last segment (the goal nearer than "
        "`min_length` and no full-length arrival) is counted apart, as *short last*, not as a violation. "
        "*Alone* plans each aircraft by itself (`uavplan.plan_mission`) on the same "
        "field and counts the pairs that then come closer than the separation.",
        "",
        f"Separation {SEPARATION:g} m, the planner's defaults otherwise.",
        "",
        "| fleet | aircraft | arrived | separation losses | least separation, m "
        "| obstacle or limit violations | short last "
        "| steps | step p50, ms | step p90, ms | step max, ms | window p50 per aircraft, ms "
        "| pairs in conflict alone | least separation alone, m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['aircraft']} | {r['arrived']} | {r['separation_losses']} | "
            f"{r['min_separation']:.3f} | {r['violations']} | {r['short_last_arrivals']} | {r['steps']} | "
            f"{r['step_ms_p50']:.1f} | "
            f"{r['step_ms_p90']:.1f} | {r['step_ms_max']:.1f} | {r['per_aircraft_window_ms_p50']:.2f} | "
            f"{r['alone_conflicts']} | {r['alone_min_separation']:.3f} |"
        )
    total = sum(r["aircraft"] for r in rows)
    arrived = sum(r["arrived"] for r in rows)
    lines += [
        "",
        f"In all: {arrived} of {total} aircraft arrived ({100 * arrived / max(total, 1):.1f}%), "
        f"{sum(r['separation_losses'] for r in rows)} separation losses, "
        f"{sum(r['violations'] for r in rows)} obstacle or limit violations; "
        f"planned alone, {sum(r['alone_conflicts'] for r in rows)} pairs would have lost separation.",
        "",
    ]
    g = res.get("growth")
    if g:
        lines += [
            "## Growing keep-out radii",
            "",
            f"Paper random fields (seeds from {res['first_seed']}) with three movers each crossing the "
            "diagonal, their radii growing 0.2 to 0.6 m/s from time 0. Every segment flown and left "
            "committed to is checked against the grown radius at every instant by "
            "`bench.fleet_verifier.growing_clearance` (dense samples refined by a bounded minimisation).",
            "",
            "| missions | arrived | segments inside a grown radius | planned as if radii did not grow: "
            "segments inside / missions with any |",
            "|---|---|---|---|",
            f"| {g['missions']} | {g['arrived']} | {g['incursions']} | "
            f"{g['ignoring_growth_incursions']} / {g['ignoring_growth_missions']} |",
            "",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.fleet", description=__doc__.splitlines()[0])
    parser.add_argument("--swaps", default="8,16,32,64,100", help="swap fleet sizes")
    parser.add_argument("--crossings", default="8,16,32,64", help="crossing fleet sizes")
    parser.add_argument("--seeds", type=int, default=2, help="fleets of each size")
    parser.add_argument("--first-seed", type=int, default=1001)
    parser.add_argument("--growth-fields", type=int, default=30, help="paper fields with growing movers")
    parser.add_argument("--markdown", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    fleets = []
    for kind, sizes in (("swap", args.swaps), ("crossing", args.crossings)):
        for n in [int(x) for x in sizes.split(",") if x]:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                doc = swap(n, seed) if kind == "swap" else crossing(n, seed)
                row = run_one(doc)
                print(json.dumps(row), flush=True)
                fleets.append(row)
    growth = growth_study(args.first_seed, args.growth_fields)
    print(json.dumps(growth), flush=True)
    res = {
        "command": " ".join(["python -m bench.fleet", *(sys.argv[1:] if argv is None else argv)]),
        "growth": growth,
        "machine": f"{platform.machine()} {platform.system()}, {platform.python_version()}",
        "date": time.strftime("%Y-%m-%d"),
        "first_seed": args.first_seed,
        "fleets": fleets,
    }
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(render(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
