"""The ``uavplan`` command line: plan, scenario, exit codes and error messages."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from uavplan import scenarios
from uavplan.cli import main

from bench.verifier import bezier_eval, verify_mission

SUMMARY_ROWS = ("status", "segments", "length m", "time s", "energy J", "min clearance m", "median window ms")


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def table(out: str) -> dict[str, str]:
    rows = {}
    for line in out.splitlines():
        key, _, value = line.partition("  ")
        rows[key.strip()] = value.strip()
    return rows


def write(tmp_path: Path, doc: Any, name: str = "s.json") -> str:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return str(path)


def test_plan_without_a_file_flies_the_default_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["plan"], capsys)
    rows = table(out)
    assert code == 0
    for key in (*SUMMARY_ROWS, "p99 window ms"):
        assert key in rows, out
    assert rows["status"] == "reached_goal"
    assert rows["scenario"] == scenarios.default_scenario()["name"]
    assert int(rows["segments"]) > 0 and float(rows["length m"]) >= 100 * 2**0.5 - 1e-6


def test_plan_a_file_writes_a_verified_result(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = scenarios.figure9("code")
    out_file = tmp_path / "result.json"
    code, out, _ = run(
        ["plan", write(tmp_path, scenario), "--objective", "time", "--out", str(out_file)], capsys
    )
    assert code == 0, out
    result = json.loads(out_file.read_text())
    assert result["reached_goal"] and result["objective"] == "time"
    assert table(out)["segments"] == str(len(result["segments"]))
    report = verify_mission(result, scenario)
    assert report.ok, report.violations
    # The speed rows against the verifier's own dense evaluation of the curves.
    t = np.linspace(0.0, 1.0, 4001)
    fastest, slowest = 0.0, math.inf
    for seg in result["segments"]:
        pts = bezier_eval(seg["control_points"], t)[0]
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(t)
        fastest = max(fastest, float(chords.max()) / (seg["end_time"] - seg["start_time"]))
        slowest = min(slowest, float(chords.min()) / (seg["end_time"] - seg["start_time"]))
    assert math.isclose(float(table(out)["peak speed m/s"]), fastest, abs_tol=0.01)
    assert math.isclose(float(table(out)["min speed m/s"]), slowest, abs_tol=0.01)
    # The scenario bounds instantaneous speeds (the default): both rows lie within them.
    lim = scenario["limits"]
    assert lim["instantaneous_speed_limits"]
    low, high = lim["min_length"] / lim["segment_time"], lim["max_length"] / lim["segment_time"]
    assert (
        low - 0.005
        <= float(table(out)["min speed m/s"])
        <= float(table(out)["peak speed m/s"])
        <= high + 0.005
    )
    assert table(out)["left on backup"] == "-"  # it arrived: nothing is left to fly


def test_plan_full_knowledge(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["plan", write(tmp_path, scenarios.figure10("paper")), "--full-knowledge"], capsys)
    assert code == 0
    assert table(out)["mode"] == "full_knowledge"


def test_goal_not_reached_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        ["plan", write(tmp_path, scenarios.figure10("paper")), "--time-budget-ms", "1"], capsys
    )
    assert code == 1
    assert table(out)["status"] == "deadline"


def test_a_goal_it_cannot_reach_ends_holding_and_says_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ring = [
        {
            "center": [100 + 12 * math.cos(2 * math.pi * k / 24), 100 + 12 * math.sin(2 * math.pi * k / 24)],
            "radius": 3.0,
        }
        for k in range(24)
    ]
    out_file = tmp_path / "result.json"
    code, out, _ = run(["plan", write(tmp_path, {"static_obstacles": ring}), "--out", str(out_file)], capsys)
    rows = table(out)
    assert code == 1
    assert rows["status"] == "holding"
    assert "no progress" in rows["reason"]  # why it holds
    result = json.loads(out_file.read_text())
    assert rows["left on backup"] == f"{len(result['backup'])} segments, closed lap of {result['backup_lap']}"
    assert result["backup_lap"] >= 3


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ({"limits": {"min_length": 30.0}}, "limits.max_length"),
        ({"static_obstacles": [{"center": [5, 5], "radius": -1}]}, "static_obstacles.0.radius"),
        ({"start": [50, 50], "static_obstacles": [{"center": [50, 50], "radius": 2}]}, "static_obstacles[0]"),
        ({"segments_per_window": 12}, "segments_per_window"),
        ({"goal": [1, 2, 3]}, "goal"),
        ({"wind": 3}, "wind"),
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
    ],
)
def test_invalid_input_exits_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], doc: Any, needle: str
) -> None:
    code, out, err = run(["plan", write(tmp_path, doc)], capsys)
    assert code == 2
    assert "invalid input" in err and needle in err, err
    assert out == ""


def test_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["plan", str(tmp_path / "nope.json")], capsys)
    assert code == 2 and "cannot read" in err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--seed", "5"], scenarios.paper_random(5)),
        (["--seed", "2", "--kind", "dense"], scenarios.dense(2)),
        (["--kind", "figure9", "--variant", "code"], scenarios.figure9("code")),
        (["--kind", "figure10", "--objective", "energy"], scenarios.figure10("paper", "energy")),
    ],
)
def test_scenario_writes_the_generator_document(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], expected: dict
) -> None:
    out_file = tmp_path / "scenario.json"
    code, _, _ = run(["scenario", *argv, "--out", str(out_file)], capsys)
    assert code == 0
    assert json.loads(out_file.read_text()) == expected
    code, out, _ = run(["scenario", *argv], capsys)
    assert code == 0 and json.loads(out) == expected


@pytest.mark.parametrize(("argv", "field"), [(["--seed", "-1"], "seed"), (["--seed", str(2**64)], "seed")])
def test_scenario_the_generator_refuses_exits_2_naming_the_field(
    capsys: pytest.CaptureFixture[str], argv: list[str], field: str
) -> None:
    code, out, err = run(["scenario", *argv], capsys)
    assert code == 2 and out == ""
    assert f"invalid input: {field}:" in err, err


def test_scenario_file_round_trips_through_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "paper7.json"
    assert run(["scenario", "--seed", "7", "--out", str(path)], capsys)[0] == 0
    code, out, _ = run(["plan", str(path)], capsys)
    assert code in (0, 1)
    assert table(out)["scenario"] == "paper_random-7"


def test_bad_arguments_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["scenario", "--kind", "nope"],
        ["plan", "--objective", "fuel"],
        [],
        ["plan", "--time-budget-ms", "-1"],
    ):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    capsys.readouterr()


def test_module_entry_point_exit_codes(tmp_path: Path) -> None:
    bad = write(tmp_path, {"limits": {"segment_time": 0}})
    proc = subprocess.run(
        [sys.executable, "-m", "uavplan.cli", "plan", bad], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2 and "limits.segment_time" in proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "uavplan.cli", "scenario", "--kind", "figure9"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and json.loads(proc.stdout)["name"] == "figure9-paper"
