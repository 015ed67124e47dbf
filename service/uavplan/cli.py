"""The ``uavplan`` command line.

``uavplan serve [--host H] [--port P] [--workers N]``
    Run the HTTP service (uvicorn); defaults from ``UAVPLAN_HOST``/``PORT``/``WORKERS``.
``uavplan plan [FILE.json] [--objective O] [--out result.json] [--full-knowledge] [--time-budget-ms MS]``
    Plan a mission from a scenario document (``-`` reads stdin; no file plans
    :func:`uavplan.scenarios.default_scenario`) and print a summary table.
    Exit 0 when the goal was reached, 1 when not, 2 on invalid input.
``uavplan scenario --seed N [--kind paper|dense|figure9|figure10] [--variant paper|code] [--out FILE]``
    Write a scenario document (stdout without ``--out``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any, TextIO

EXIT_OK, EXIT_NOT_REACHED, EXIT_INVALID = 0, 1, 2


class _Invalid(Exception):
    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"invalid {field}: {reason}")
        self.field, self.reason = field, reason


def _load(path: str | None) -> dict[str, Any]:
    from uavplan import scenarios

    if path is None:
        return scenarios.default_scenario()
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
    except OSError as e:
        raise _Invalid("FILE", f"cannot read {path}: {e.strerror or e}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise _Invalid("FILE", f"{path} is not valid JSON: {e}") from None
    if not isinstance(doc, dict):
        raise _Invalid("FILE", f"{path} must hold a JSON object (a scenario document)")
    return doc


#: Mission files read by ``uavplan.airspace.imports`` rather than as scenario documents.
MISSION_FILE_SUFFIXES = (".plan", ".waypoints", ".txt", ".wpl", ".geojson")


def _load_mission(path: str | None) -> dict[str, Any]:
    """A scenario document, or a mission file (QGroundControl ``.plan``, ``QGC WPL 110``, GeoJSON)
    read as one; what an import does not carry over is warned on stderr."""
    is_file = path is not None and path != "-" and Path(path).suffix.lower() in MISSION_FILE_SUFFIXES
    doc = None if is_file else _load(path)
    if doc is not None and doc.get("fileType") != "Plan" and doc.get("type") != "FeatureCollection":
        return doc
    from uavplan.airspace import GeoInputError, imports

    try:
        if doc is None:
            imported = imports.load(str(path))
        elif doc.get("fileType") == "Plan":
            imported = imports.from_qgc_plan(doc)
        else:
            imported = imports.from_geojson(doc)
    except GeoInputError as e:
        raise _Invalid(e.field, e.reason) from None
    for message in imported.warnings:
        print(f"uavplan: warning: {message}", file=sys.stderr)
    return imported.scenario


class _AsGiven:
    """A local document: planned and answered as it is (without the airspace libraries' import)."""

    def __init__(self, scenario: dict[str, Any]) -> None:
        self.scenario = scenario

    def answer(self, result: dict[str, Any]) -> dict[str, Any]:
        return result


def _localised(doc: dict[str, Any]) -> Any:
    """The document made local (a ``LocalScenario``); warnings go to stderr."""
    from uavplan._api import _looks_geographic

    if not _looks_geographic(doc):
        return _AsGiven(doc)
    from uavplan.airspace import GeoInputError
    from uavplan.airspace.document import localise

    try:
        local = localise(doc)
    except GeoInputError as e:
        raise _Invalid(e.field, e.reason) from None
    for message in local.warnings:
        print(f"uavplan: warning: {message}", file=sys.stderr)
    return local


def _validate(doc: dict[str, Any]) -> dict[str, Any]:
    from uavplan.service.schemas import Scenario

    return _validated(doc, Scenario.model_validate, lambda m: m.scenario_doc())


def _validated(doc: dict[str, Any], parse: Any, core: Any) -> dict[str, Any]:
    """``core(parse(doc))``, a pydantic error as an ``_Invalid`` naming the field."""
    from pydantic import ValidationError

    try:
        result: dict[str, Any] = core(parse(doc))
        return result
    except ValidationError as e:
        err = e.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "scenario"
        raise _Invalid(field, str(err["msg"]).removeprefix("Value error, ")) from None


def _pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


def speed_range(segments: list[dict[str, Any]]) -> tuple[float | None, float | None]:
    """The least and the greatest instantaneous speed of the path flown, m/s, from its segments'
    ``min_speed`` and ``max_speed``. Shown beside the energy because the paper's efficiency model
    makes a brief peak very expensive, and because with ``instantaneous_speed_limits`` both must
    stay within [min_length, max_length] / segment_time."""
    lows = [float(s["min_speed"]) for s in segments if s.get("min_speed") is not None]
    highs = [float(s["max_speed"]) for s in segments if s.get("max_speed") is not None]
    return (min(lows) if lows else None, max(highs) if highs else None)


def summary_rows(result: dict[str, Any]) -> list[tuple[str, str]]:
    m = result.get("metrics") or {}
    ms = [float(w["wall_time_ms"]) for w in result.get("windows", []) if w.get("wall_time_ms") is not None]

    def f(x: Any, digits: int) -> str:
        return "-" if x is None else f"{float(x):.{digits}f}"

    backup = result.get("backup") or []
    left = f"{len(backup)} segments, closed lap of {result.get('backup_lap', 0)}" if backup else "-"
    low, peak = speed_range(result.get("segments", []))
    return [
        ("scenario", str(result.get("name") or "-")),
        ("mode", str(result.get("mode", "-"))),
        ("objective", str(result.get("objective", "-"))),
        ("status", str(result.get("status"))),
        ("reason", str(result.get("reason") or "-")),
        ("segments", str(m.get("segments", len(result.get("segments", []))))),
        ("left on backup", left),
        ("length m", f(m.get("length"), 2)),
        ("time s", f(m.get("time"), 2)),
        ("energy J", f(m.get("energy"), 1)),
        ("min speed m/s", f(low, 2)),
        ("peak speed m/s", f(peak, 2)),
        ("min clearance m", f(m.get("min_clearance"), 3)),
        ("windows", str(len(ms))),
        ("median window ms", f(statistics.median(ms), 2) if ms else "-"),
        ("p99 window ms", f(_pct(ms, 0.99), 2) if ms else "-"),
    ]


def _print_table(rows: list[tuple[str, str]], out: TextIO) -> None:
    w = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{w}}  {v}", file=out)


def cmd_plan(args: argparse.Namespace) -> int:
    import uavplan

    try:
        local = _localised(_load_mission(args.file))
        doc = local.scenario
        if args.objective:
            doc = {**doc, "objective": args.objective}
        scenario = _validate(doc)
        fn = uavplan.plan_full_knowledge if args.full_knowledge else uavplan.plan_mission
        result = local.answer(fn(scenario, time_budget_ms=args.time_budget_ms).to_dict())
    except _Invalid as e:
        print(f"uavplan plan: invalid input: {e.field}: {e.reason}", file=sys.stderr)
        return EXIT_INVALID
    except uavplan.InvalidInputError as e:
        print(f"uavplan plan: invalid input: {e.field}: {e.reason}", file=sys.stderr)
        return EXIT_INVALID
    except uavplan.PlanningError as e:
        print(f"uavplan plan: no plan: {e.reason}", file=sys.stderr)
        return EXIT_NOT_REACHED
    result = {"name": scenario.get("name"), **result}
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    if args.plot:
        from uavplan.plot import plot_mission

        plot_mission(result, scenario, args.plot)
    _print_table(summary_rows(result), sys.stdout)
    return EXIT_OK if result.get("reached_goal") else EXIT_NOT_REACHED


def fleet_rows(result: dict[str, Any]) -> list[tuple[str, str]]:
    """The summary table of a fleet mission's answer."""
    statuses: dict[str, int] = {}
    for a in result["aircraft"]:
        statuses[a["status"]] = statuses.get(a["status"], 0) + 1
    steps = [s["wall_time_ms"] for s in result["steps"]]
    closest = result.get("closest")
    rows = [
        ("aircraft", str(len(result["aircraft"]))),
        ("status", ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))),
        ("separation", f"{result['separation']:g} m"),
        (
            "min separation",
            "n/a"
            if closest is None
            else f"{closest['distance']:.3f} m ({closest['pair'][0]} and {closest['pair'][1]} "
            f"at t = {closest['time']:.2f} s)",
        ),
        ("steps", str(len(steps))),
    ]
    if steps:
        rows.append(("step time", f"median {_pct(steps, 50):.1f} ms, max {max(steps):.1f} ms"))
    return rows


def cmd_fleet(args: argparse.Namespace) -> int:
    import uavplan
    from uavplan.service.schemas import FleetMissionRequest

    try:
        doc = _validated(_load(args.file), FleetMissionRequest.model_validate, lambda m: m.core_doc())
        result = uavplan.plan_fleet_mission(doc, time_budget_ms=args.time_budget_ms)
    except (_Invalid, uavplan.InvalidInputError) as e:
        print(f"uavplan fleet: invalid input: {e.field}: {e.reason}", file=sys.stderr)
        return EXIT_INVALID
    except uavplan.PlanningError as e:
        print(f"uavplan fleet: no plan: {e.reason}", file=sys.stderr)
        return EXIT_NOT_REACHED
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    _print_table(fleet_rows(result), sys.stdout)
    arrived = all(a["status"] == "reached_goal" for a in result["aircraft"])
    return EXIT_OK if arrived else EXIT_NOT_REACHED


def _origin(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not LAT,LON[,ALT]: {text!r}") from None
    if len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(f"not LAT,LON[,ALT]: {text!r}")
    return values


def cmd_export(args: argparse.Namespace) -> int:
    import uavplan

    try:
        result = _load(args.result)
        # A geographic scenario, or the answer to one, names its own origin, start time and altitude.
        settings = {"tolerance": args.tolerance}
        if args.altitude is not None:
            settings["altitude"] = args.altitude
        text = uavplan.export(
            result,
            args.format,
            origin=args.origin,
            start_time=args.start_time,
            scenario=_load_mission(args.scenario) if args.scenario else None,
            **settings,
        )
    except (_Invalid, uavplan.GeoInputError) as e:
        print(f"uavplan export: invalid input: {e.field}: {e.reason}", file=sys.stderr)
        return EXIT_INVALID
    if args.out:
        Path(args.out).write_text(text)
        print(f"wrote {args.out} ({args.format})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def cmd_scenario(args: argparse.Namespace) -> int:
    import uavplan
    from uavplan import scenarios

    try:
        doc = scenarios.generate(args.kind, args.seed, args.objective, args.variant)
    except uavplan.InvalidInputError as e:
        print(f"uavplan scenario: invalid input: {e.field}: {e.reason}", file=sys.stderr)
        return EXIT_INVALID
    text = json.dumps(doc, indent=2) + "\n"
    if args.out:
        Path(args.out).write_text(text)
        print(f"wrote {args.out} ({doc['name']})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def cmd_serve(args: argparse.Namespace) -> int:
    from uavplan.service.server import serve

    serve(host=args.host, port=args.port, workers=args.workers)
    return EXIT_OK


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (v > 0 and v != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavplan", description="Receding-horizon UAV path planner")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("serve", help="run the HTTP service")
    s.add_argument("--host", default=None, help="bind address (UAVPLAN_HOST, default 127.0.0.1)")
    s.add_argument("--port", type=int, default=None, help="port (UAVPLAN_PORT, default 8000)")
    s.add_argument("--workers", type=int, default=None, help="worker processes (UAVPLAN_WORKERS, default 1)")
    s.set_defaults(func=cmd_serve)

    pl = sub.add_parser("plan", help="plan a mission from a scenario file and print a summary")
    pl.add_argument("file", nargs="?", default=None, help="scenario JSON ('-' = stdin; default: built-in)")
    pl.add_argument("--objective", choices=("length", "time", "energy"), default=None)
    pl.add_argument("--out", default=None, help="write the full result JSON here")
    pl.add_argument("--full-knowledge", action="store_true", help="optimise with every obstacle known")
    pl.add_argument("--time-budget-ms", type=_positive, default=None, help="wall-clock budget of the mission")
    pl.add_argument("--plot", default=None, help="also draw the mission to this image (needs the viz extra)")
    pl.set_defaults(func=cmd_plan)

    fl = sub.add_parser("fleet", help="fly a fleet mission from a fleet document and print a summary")
    fl.add_argument("file", help="fleet mission JSON ('-' = stdin)")
    fl.add_argument("--out", default=None, help="write the full result JSON here")
    fl.add_argument("--time-budget-ms", type=_positive, default=None, help="wall-clock budget of the mission")
    fl.set_defaults(func=cmd_fleet)

    ex = sub.add_parser("export", help="write a planned mission in an airspace format, in WGS84")
    ex.add_argument("result", help="a mission result JSON (uavplan plan --out), '-' = stdin")
    # Checked by uavplan.export (a clear error naming the formats), so that building the parser does
    # not load the airspace libraries.
    ex.add_argument("--format", required=True, help="geojson, qgc-plan, wpl or f3548")
    ex.add_argument(
        "--origin",
        default=None,
        type=_origin,
        help="LAT,LON[,ALT] of the local frame's origin (default: the scenario's or the result's)",
    )
    ex.add_argument("--start-time", default=None, help="RFC 3339 time of mission time 0 (f3548 needs it)")
    ex.add_argument(
        "--altitude",
        type=float,
        default=None,
        help="flight height above the origin, m (default: the scenario's, or 50)",
    )
    ex.add_argument("--tolerance", type=_positive, default=0.5, help="polyline-to-curve distance, m")
    ex.add_argument(
        "--scenario",
        default=None,
        help="the scenario JSON (local or geographic), for its no-fly circles and zones",
    )
    ex.add_argument("--out", default=None, help="write here rather than to stdout")
    ex.set_defaults(func=cmd_export)

    sc = sub.add_parser("scenario", help="write a scenario document")
    sc.add_argument("--seed", type=int, default=1)
    sc.add_argument("--kind", choices=("paper", "dense", "figure9", "figure10"), default="paper")
    sc.add_argument("--variant", choices=("paper", "code"), default="paper", help="figure 9/10 velocities")
    sc.add_argument("--objective", choices=("length", "time", "energy"), default="length")
    sc.add_argument("--out", default=None)
    sc.set_defaults(func=cmd_scenario)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
