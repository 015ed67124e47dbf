import ast
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.tangent_graph import shortest_path

_PATH = Path(__file__).resolve().parents[1] / "service" / "uavplan" / "scenarios.py"
# Load the file directly: importing the ``uavplan`` package would need the
# compiled extension, and this module must not depend on it.
_spec = importlib.util.spec_from_file_location("uavplan_scenarios", _PATH)
sc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sc)

FIELDS = {
    "name",
    "start",
    "goal",
    "static_obstacles",
    "dynamic_obstacles",
    "limits",
    "segments_per_window",
    "objective",
}


def clearance_to(points, doc):
    c = np.array([o["center"] for o in doc["static_obstacles"]])
    r = np.array([o["radius"] for o in doc["static_obstacles"]])
    return np.min(np.linalg.norm(c[None] - np.asarray(points)[:, None], axis=2) - r)


def check_common(doc):
    assert set(doc) == FIELDS
    assert doc["start"] == [0.0, 0.0] and doc["goal"] == [100.0, 100.0]
    assert doc["limits"] == {
        "segment_time": 1.0,
        "min_length": 10.0,
        "max_length": 15.0,
        "min_turn_radius": 5.0,
    }
    assert doc["segments_per_window"] == 3
    assert json.loads(json.dumps(doc)) == doc  # plain JSON types only


def test_only_numpy_and_stdlib_imports():
    tree = ast.parse(_PATH.read_text())
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "no relative imports"
            mods.add(node.module.split(".")[0])
    assert mods <= {"__future__", "json", "collections", "pathlib", "typing", "numpy"}


@pytest.mark.parametrize("seed", [0, 1, 2, 7, 123])
def test_paper_random_invariants(seed):
    doc = sc.paper_random(seed)
    check_common(doc)
    obs = doc["static_obstacles"]
    assert 40 <= len(obs) <= 60
    assert doc["dynamic_obstacles"] == []
    assert doc["objective"] == "length"
    for o in obs:
        assert 4.0 <= o["radius"] <= 7.0
        assert all(5.0 <= x <= 95.0 for x in o["center"])
    assert clearance_to([doc["start"], doc["goal"]], doc) >= 1.0


def test_paper_random_deterministic_and_varied():
    assert sc.paper_random(3) == sc.paper_random(3)
    assert sc.paper_random(3) != sc.paper_random(4)
    assert sc.paper_random(3, "energy")["objective"] == "energy"
    assert sc.paper_random(3, "energy")["static_obstacles"] == sc.paper_random(3)["static_obstacles"]
    counts = {len(sc.paper_random(s)["static_obstacles"]) for s in range(20)}
    assert len(counts) > 5  # the count really is drawn
    with pytest.raises(ValueError):
        sc.paper_random(1, "speed")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_dense_invariants_and_corridor(seed):
    doc = sc.dense(seed)
    assert doc == sc.dense(seed)
    check_common(doc)
    obs = doc["static_obstacles"]
    assert 80 <= len(obs) <= 120
    for o in obs:
        assert 2.0 <= o["radius"] <= 5.0
        assert all(5.0 <= x <= 95.0 for x in o["center"])
    assert clearance_to([doc["start"], doc["goal"]], doc) >= 2.0
    assert sc.corridor_exists(doc, clearance=1.0)
    # Independent check: the exact shortest path with radii grown by the
    # corridor clearance exists.
    res = shortest_path(doc["start"], doc["goal"], obs, inflate=1.0)
    assert res.found and math.isfinite(res.length)


def test_corridor_check_detects_a_wall():
    wall = [{"center": [float(x), 100.0 - x], "radius": 4.0} for x in np.arange(0, 101, 5)]
    doc = sc.with_defaults({"static_obstacles": wall})
    assert not sc.corridor_exists(doc)
    gap = [o for o in wall if o["center"][0] != 50]  # a 6.1 m wide gap
    doc = sc.with_defaults({"static_obstacles": gap})
    assert sc.corridor_exists(doc, clearance=1.0)
    assert not sc.corridor_exists(doc, clearance=3.0)
    assert sc.corridor_exists(sc.with_defaults({}))


def test_figure9():
    for variant, vy in (("paper", -6.25), ("code", 6.25)):
        doc = sc.figure9(variant)
        check_common(doc)
        dyn = doc["dynamic_obstacles"]
        assert [o["center"] for o in dyn] == [[75, 25], [95, 25], [75, 5]]
        assert all(o["radius"] == 7.0 for o in dyn)
        assert all(o["velocity"] == [-6.25, vy] for o in dyn)
        assert doc["static_obstacles"] == [{"center": [10.0, 90.0], "radius": 4.0}]
    with pytest.raises(ValueError):
        sc.figure9("other")


def test_figure10():
    for variant, s in (("paper", 4.0), ("code", 5.0)):
        doc = sc.figure10(variant, objective="time")
        check_common(doc)
        assert doc["objective"] == "time"
        a, b = doc["dynamic_obstacles"]
        assert a == {"center": [75.0, 25.0], "radius": 10.0, "velocity": [-s, s]}
        assert b == {"center": [25.0, 75.0], "radius": 10.0, "velocity": [s, -s]}
        # The static obstacle is far from the start-goal diagonal.
        (cx, cy), r = doc["static_obstacles"][0].values()
        assert abs(cx - cy) / math.sqrt(2) - r > 50


def test_default_and_write(tmp_path):
    assert sc.default_scenario() == sc.paper_random(1)
    paths = sc.write_scenarios(tmp_path, seeds=[1, 2], objectives=("length", "energy"))
    names = {p.name for p in paths}
    assert "default.json" in names
    assert "paper_random-2.json" in names and "dense-1-energy.json" in names
    assert "figure9-code.json" in names and "figure10-paper-energy.json" in names
    assert len(paths) == 1 + 2 * (2 * 2 + 4)
    assert json.loads((tmp_path / "dense-2.json").read_text()) == sc.dense(2)
    assert json.loads((tmp_path / "figure10-code.json").read_text()) == sc.figure10("code")


def test_with_defaults_fills_paper_values():
    doc = sc.with_defaults({"limits": {"max_length": 20.0}, "start_velocity": [1, 2]})
    assert doc["limits"]["max_length"] == 20.0
    assert doc["limits"]["min_length"] == 10.0
    assert doc["start_velocity"] == [1.0, 2.0]
    assert doc["objective"] == "length" and doc["segments_per_window"] == 3
