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
    # The peak speed row against the verifier's own dense evaluation of the curves.
    t = np.linspace(0.0, 1.0, 4001)
    dense = 0.0
    for seg in result["segments"]:
        pts = bezier_eval(seg["control_points"], t)[0]
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(t)
        dense = max(dense, float(chords.max()) / (seg["end_time"] - seg["start_time"]))
    assert math.isclose(float(table(out)["peak speed m/s"]), dense, abs_tol=0.01)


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
