"""The benchmark command's --quick path, end to end, into a temporary directory."""

from __future__ import annotations

import json

import numpy as np
import pytest
from uavplan import scenarios

pytest.importorskip("matplotlib")
pytest.importorskip("scipy")

from bench import ompl_baseline  # noqa: E402
from bench.__main__ import main  # noqa: E402
from bench.studies_core import GUIDANCE  # noqa: E402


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

    # Study 7: OMPL's polylines, re-checked here from the JSON alone.
    s7 = st["ompl"]
    if ompl_baseline.available():
        assert s7["available"] and s7["fields"] == list(range(1, res["config"]["ompl_fields"] + 1))
        solved = [r for r in s7["per_field"] if r["success"]]
        assert solved and s7["summary"]["solved"] == len(solved)
        assert s7["summary"]["violations"] == 0
        for r in solved:
            poly = np.asarray(r["polyline"])
            doc = scenarios.paper_random(r["seed"])
            assert np.allclose(poly[0], doc["start"]) and np.allclose(poly[-1], doc["goal"])
            circ = np.array([[*o["center"], o["radius"]] for o in doc["static_obstacles"]])
            assert all(
                ompl_baseline.segment_clear(a, b, circ) for a, b in zip(poly[:-1], poly[1:], strict=True)
            )
            assert r["ratio"] >= 1 - 1e-9  # never shorter than the exact shortest path
            assert r["corners"] == ompl_baseline.corners(poly)[0] > 0
        assert "## 7. Sampling-based reference: OMPL" in md
        assert any(line.startswith("OMPL `RRTstar`") for line in res["headline"])
    else:
        assert not s7["available"] and "OMPL (study 7) is not run" in md

    for heading in ("## Machine and versions", "## 1.", "## 2.", "## 3.", "## 4.", "## 5.", "## 6.", "## 8."):
        assert heading in md

    # Study 8: every guided mode is compared with paper guidance on the same missions, all verified.
    s8 = res["studies"]["guidance"]
    guided = set(GUIDANCE) - {"paper"}
    assert {"shortest_path", "shortest_path+hold", "shortest_path+notail"} <= guided
    assert {c["guided"] for c in s8["comparisons"]} == guided
    assert sum(r["violations"] for r in s8["rows"]) == 0
    for c in s8["comparisons"]:
        key = (c["set"], c["objective"], c["policy"])
        by = {r["guidance"]: r for r in s8["rows"] if (r["set"], r["objective"], r["policy"]) == key}
        assert by["paper"]["arrived"] == c["arrived_paper"]
        assert by[c["guided"]]["arrived"] == c["arrived_guided"]
        assert c["both_arrived"] <= min(c["arrived_paper"], c["arrived_guided"])
    # one headline per guided mode and start policy
    pairs = {(c["guided"], c["policy"]) for c in s8["comparisons"]}
    assert len(pairs) == len(guided) * len({c["policy"] for c in s8["comparisons"]})
    assert sum(1 for line in res["headline"] if line.startswith("Guidance `")) == len(pairs)
    assert "| --- |" not in md and "|---|" in md  # tables rendered
    assert "img/latency.png" in md and "img/figure7.png" in md

    # render rebuilds the report from the JSON alone
    (out / "benchmarks.md").unlink()
    assert main(["render", "--out", str(out)]) == 0
    assert (out / "benchmarks.md").read_text() == md
    assert "wrote" in capsys.readouterr().out
