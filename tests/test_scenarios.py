"""uavplan.scenarios: the Rust core's generators as Python, the service and the CLI see them.

The documented recipes are checked here on the documents, the dense fields' corridor by two
independent oracles (a numpy flood fill and bench.tangent_graph); and the documents Python and
``GET /scenarios/{kind}`` give are compared with the ones the Rust suite pins
(crates/planner/tests/generated_scenarios.rs), so all three give one field for one seed.
"""

from __future__ import annotations

import ast
import json
import math
from collections import deque
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
import uavplan
from fastapi.testclient import TestClient
from uavplan import scenarios as sc
from uavplan.service import schemas
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.tangent_graph import shortest_path

ROOT = Path(__file__).resolve().parents[1]
MODULE = ROOT / "service" / "uavplan" / "scenarios.py"
PINNED = json.loads((ROOT / "crates" / "planner" / "tests" / "data" / "generated-scenarios.json").read_text())
CORE_SCENARIO = uavplan.defaults()["scenario"]


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(api_key=None))) as c:
        yield c


def corridor_exists(
    doc: dict[str, Any],
    clearance: float = 1.0,
    bounds: tuple[float, float] | None = None,
    cell: float = 0.5,
) -> bool:
    """Whether a path with at least ``clearance`` to every static obstacle joins start and goal
    inside the square ``bounds``; by default a square around start, goal and every obstacle with
    a free margin all round, so that a corridor anywhere in the plane counts, as in the planner
    (which sets no bounds) and the dense generator.

    Conservative grid flood fill, independent of the core: a cell is free only if every point of
    it is more than ``clearance`` from every static obstacle, so ``True`` proves a corridor of
    width ``2 * clearance`` exists. It ignores the turn radius, speed limits and moving obstacles.
    """
    lo, hi = bounds or _square_around(doc, margin=clearance + 2 * cell)
    m = int(np.ceil((hi - lo) / cell))
    xs = lo + (np.arange(m) + 0.5) * cell
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    blocked = np.zeros((m, m), dtype=bool)
    pad = clearance + cell * np.sqrt(0.5)
    for o in doc.get("static_obstacles", []):
        (cx, cy), r = o["center"], o["radius"]
        blocked |= (gx - cx) ** 2 + (gy - cy) ** 2 < (r + pad) ** 2

    def index(p: Iterable[float]) -> tuple[int, int]:
        i, j = (int(np.floor((v - lo) / cell)) for v in p)
        return min(max(i, 0), m - 1), min(max(j, 0), m - 1)

    s, g = index(doc["start"]), index(doc["goal"])
    if blocked[s] or blocked[g]:
        return False
    seen = np.zeros_like(blocked)
    seen[s] = True
    queue = deque([s])
    while queue:
        i, j = queue.popleft()
        if (i, j) == g:
            return True
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < m and 0 <= b < m and not blocked[a, b] and not seen[a, b]:
                seen[a, b] = True
                queue.append((a, b))
    return False


def _square_around(doc: dict[str, Any], margin: float) -> tuple[float, float]:
    """The square holding start, goal and every static obstacle, ``margin`` to spare."""
    extents = [v for p in (doc["start"], doc["goal"]) for v in p]
    for o in doc.get("static_obstacles", []):
        extents += [c + side * o["radius"] for c in o["center"] for side in (-1.0, 1.0)]
    return min(extents) - margin, max(extents) + margin


def clearance_to(points, doc):
    c = np.array([o["center"] for o in doc["static_obstacles"]])
    r = np.array([o["radius"] for o in doc["static_obstacles"]])
    return np.min(np.linalg.norm(c[None] - np.asarray(points)[:, None], axis=2) - r)


def check_common(doc):
    """The fields every generated document has: the core's scenario document, its defaults
    where the generator sets nothing, plain JSON values."""
    assert set(doc) == set(CORE_SCENARIO)
    assert doc["start"] == [0.0, 0.0] and doc["goal"] == [100.0, 100.0]
    assert doc["limits"] == {
        "segment_time": 1.0,
        "min_length": 10.0,
        "max_length": 15.0,
        "min_turn_radius": 5.0,
        "instantaneous_speed_limits": True,
    }
    assert doc["segments_per_window"] == 3 and doc["start_velocity"] is None
    assert doc["backup"] is True and doc["viability_tail"] == 0
    keys = ("aircraft", "guidance", "start_policy", "viability_tail", "room_to_hold", "safety_margin")
    for key in (*keys, "backup", "hold_horizon"):
        assert doc[key] == CORE_SCENARIO[key], key
    assert json.loads(json.dumps(doc)) == doc  # plain JSON types only


def test_the_module_generates_nothing_itself():
    # Only the standard library and the core: no random draws, no numpy, in Python.
    tree = ast.parse(MODULE.read_text())
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "no relative imports"
            mods.add(node.module.split(".")[0])
    assert mods <= {"__future__", "json", "collections", "pathlib", "typing", "uavplan"}, mods


@pytest.mark.parametrize("pinned", PINNED, ids=lambda p: p["scenario"]["name"])
def test_python_gives_the_documents_rust_pins(pinned):
    assert sc.generate(**pinned["request"]) == pinned["scenario"]


@pytest.mark.parametrize("pinned", PINNED, ids=lambda p: p["scenario"]["name"])
def test_the_service_gives_the_documents_rust_pins(client, pinned):
    request = dict(pinned["request"])
    r = client.get(f"/scenarios/{request.pop('kind')}", params=request)
    assert r.status_code == 200, r.text
    assert r.json() == pinned["scenario"]


def test_the_named_generators_are_the_pinned_kinds():
    by_name = {p["scenario"]["name"]: p["scenario"] for p in PINNED}
    assert sc.paper_random(1) == sc.default_scenario() == by_name["paper_random-1"]
    assert sc.paper_random(4, "energy") == by_name["paper_random-4-energy"]
    assert sc.dense(2) == by_name["dense-2"]
    assert sc.figure9("code") == by_name["figure9-code"]
    assert sc.figure10("paper", "time") == by_name["figure10-paper-time"]


@pytest.mark.parametrize("seed", [0, 1, 2, 7, 123, 2**64 - 1])
def test_paper_random_invariants(seed):
    doc = sc.paper_random(seed)
    check_common(doc)
    assert doc["name"] == f"paper_random-{seed}"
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
    assert sc.paper_random(np.int64(3)) == sc.paper_random(3)
    energy = sc.paper_random(3, "energy")
    assert energy["objective"] == "energy" and energy["name"] == "paper_random-3-energy"
    assert energy["static_obstacles"] == sc.paper_random(3)["static_obstacles"]
    counts = {len(sc.paper_random(s)["static_obstacles"]) for s in range(20)}
    assert len(counts) > 5  # the count really is drawn


@pytest.mark.parametrize("seed", [1, 2, 3, 18])
def test_dense_invariants_and_corridor(seed):
    doc = sc.dense(seed)
    assert doc == sc.dense(seed)
    check_common(doc)
    assert doc["name"] == f"dense-{seed}"
    obs = doc["static_obstacles"]
    assert 80 <= len(obs) <= 120
    for o in obs:
        assert 2.0 <= o["radius"] <= 5.0
        assert all(5.0 <= x <= 95.0 for x in o["center"])
    assert clearance_to([doc["start"], doc["goal"]], doc) >= 2.0
    assert corridor_exists(doc, clearance=1.0)
    # Independent check: the exact shortest path with radii grown by the
    # corridor clearance exists.
    res = shortest_path(doc["start"], doc["goal"], obs, inflate=1.0)
    assert res.found and math.isfinite(res.length)


def test_corridor_check_detects_a_wall():
    wall = [{"center": [float(x), 100.0 - x], "radius": 4.0} for x in np.arange(0, 101, 5)]
    doc = {"start": [0.0, 0.0], "goal": [100.0, 100.0], "static_obstacles": wall}
    paper_square = (0.0, 100.0)
    assert not corridor_exists(doc, bounds=paper_square)
    assert corridor_exists(doc)  # round an end of the wall, outside the square
    gap = [o for o in wall if o["center"][0] != 50]  # a 6.1 m wide gap
    doc = {**doc, "static_obstacles": gap}
    assert corridor_exists(doc, clearance=1.0, bounds=paper_square)
    assert not corridor_exists(doc, clearance=3.0, bounds=paper_square)
    ring = [
        {"center": [50 + 30 * math.cos(a), 50 + 30 * math.sin(a)], "radius": 4.0}
        for a in np.linspace(0, 2 * math.pi, 40, endpoint=False)
    ]
    assert not corridor_exists({**doc, "goal": [50.0, 50.0], "static_obstacles": ring})


def test_figure9():
    for variant, vy in (("paper", -6.25), ("code", 6.25)):
        doc = sc.figure9(variant)
        check_common(doc)
        assert doc["name"] == f"figure9-{variant}"
        dyn = doc["dynamic_obstacles"]
        assert [o["center"] for o in dyn] == [[75, 25], [95, 25], [75, 5]]
        assert all(o["radius"] == 7.0 for o in dyn)
        assert all(o["velocity"] == [-6.25, vy] for o in dyn)
        assert doc["static_obstacles"] == [{"center": [10.0, 90.0], "radius": 4.0}]


def test_figure10():
    for variant, s in (("paper", 4.0), ("code", 5.0)):
        doc = sc.figure10(variant, objective="time")
        check_common(doc)
        assert doc["objective"] == "time" and doc["name"] == f"figure10-{variant}-time"
        a, b = doc["dynamic_obstacles"]
        assert a == {"center": [75.0, 25.0], "radius": 10.0, "velocity": [-s, s]}
        assert b == {"center": [25.0, 75.0], "radius": 10.0, "velocity": [s, -s]}
        # The static obstacle is far from the start-goal diagonal.
        (cx, cy), r = doc["static_obstacles"][0].values()
        assert abs(cx - cy) / math.sqrt(2) - r > 50


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: sc.generate("sparse"), "kind"),
        (lambda: sc.paper_random(-1), "seed"),
        (lambda: sc.paper_random(2**64), "seed"),
        (lambda: sc.paper_random(True), "seed"),
        (lambda: sc.dense(1.5), "seed"),
        (lambda: sc.paper_random(1, "speed"), "objective"),
        (lambda: sc.figure9("other"), "variant"),
        (lambda: sc.figure10("code", 3), "objective"),
    ],
)
def test_bad_arguments_raise_invalid_input_naming_them(call, field):
    with pytest.raises(uavplan.InvalidInputError) as e:
        call()
    assert isinstance(e.value, ValueError)
    assert e.value.field == field and e.value.reason


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("/scenarios/sparse", "kind"),
        ("/scenarios/paper?seed=-1", "seed"),
        ("/scenarios/paper?seed=18446744073709551616", "seed"),
        ("/scenarios/dense?seed=two", "seed"),
        ("/scenarios/paper?objective=speed", "objective"),
        ("/scenarios/figure9?variant=other", "variant"),
    ],
)
def test_the_service_answers_bad_parameters_with_422_naming_them(client, path, field):
    r = client.get(path)
    assert r.status_code == 422, r.text
    assert [item["field"] for item in r.json()["detail"]] == [field]


def test_the_service_offers_exactly_the_cores_kinds_and_variants():
    for kind in get_args(schemas.ScenarioKind):
        for variant in get_args(schemas.FigureVariant):
            assert sc.generate(kind, 5, "length", variant)["name"]
    for kind, variant in (("Paper", "paper"), ("figure11", "paper"), ("figure9", "coded")):
        with pytest.raises(uavplan.InvalidInputError):
            sc.generate(kind, 5, "length", variant)


def test_default_and_write(tmp_path):
    paths = sc.write_scenarios(tmp_path, seeds=[1, 2], objectives=("length", "energy"))
    names = {p.name for p in paths}
    assert "default.json" in names
    assert "paper_random-2.json" in names and "dense-1-energy.json" in names
    assert "figure9-code.json" in names and "figure10-paper-energy.json" in names
    assert len(paths) == 1 + 2 * (2 * 2 + 4)
    assert json.loads((tmp_path / "default.json").read_text()) == sc.default_scenario()
    assert json.loads((tmp_path / "dense-2.json").read_text()) == sc.dense(2)
    assert json.loads((tmp_path / "figure10-code.json").read_text()) == sc.figure10("code")
