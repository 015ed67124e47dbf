"""The benchmark command's --quick path, end to end, into a temporary directory."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")

from bench.__main__ import main  # noqa: E402


def test_quick_writes_report_and_json(tmp_path, capsys):
    out = tmp_path / "docs"
    assert main(["all", "--quick", "--out", str(out), "--scenarios", str(tmp_path / "scenarios")]) == 0

    md = (out / "benchmarks.md").read_text()
    res = json.loads((out / "benchmarks.json").read_text())
    for name in ("latency.png", "mission.png", "figure7.png"):
        assert (out / "img" / name).stat().st_size > 1000
    assert list((tmp_path / "scenarios").glob("paper_random-1.json"))

    st = res["studies"]
    assert st["success"]["rows"] and all(r["missions"] > 0 for r in st["success"]["rows"])
    assert st["slsqp"]["rows"] and st["bound"]["rows"]
    assert st["tables"]["table1"] and st["tables"]["table2"]
    assert st["full_knowledge"]["rows"] and st["figure7"]["rows"]
    assert res["machine"]["nproc"] and res["machine"]["python"]
    # Every path the planner committed passes the independent verifier.
    assert sum(r["violations"] for r in st["success"]["rows"]) == 0
    assert any(r["arrived"] for r in st["success"]["rows"])

    for heading in ("## Machine and versions", "## 1.", "## 2.", "## 3.", "## 4.", "## 5.", "## 6."):
        assert heading in md
    assert "| --- |" not in md and "|---|" in md  # tables rendered
    assert "img/latency.png" in md and "img/figure7.png" in md

    # render rebuilds the report from the JSON alone
    (out / "benchmarks.md").unlink()
    assert main(["render", "--out", str(out)]) == 0
    assert (out / "benchmarks.md").read_text() == md
    assert "wrote" in capsys.readouterr().out
