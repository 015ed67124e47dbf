"""Convex no-fly zones through every surface (issue 19), checked with shapely, apart from the core:
every flown and committed segment, sampled densely, must stay outside every polygon. The samples
are tested as points: chords between them cut inside a curve that bends round a corner."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import uavplan
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon
from uavplan.service.app import create_app
from uavplan.service.settings import Settings

from bench.geographic import samples


def regular(cx: float, cy: float, r: float, sides: int, phase: float) -> list[list[float]]:
    return [
        [cx + r * np.cos(phase + 2 * np.pi * k / sides), cy + r * np.sin(phase + 2 * np.pi * k / sides)]
        for k in range(sides)
    ]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cx=st.floats(35, 65),
    cy=st.floats(35, 65),
    r=st.floats(5, 15),
    sides=st.integers(3, 8),
    phase=st.floats(0, 6.28),
)
def test_a_random_convex_zone_across_the_path_is_never_entered(
    cx: float, cy: float, r: float, sides: int, phase: float
) -> None:
    zone = regular(cx, cy, r, sides, phase)
    result = uavplan.plan_mission({"start": [0, 0], "goal": [100, 100], "no_fly_zones": [{"vertices": zone}]})
    d = result.to_dict()
    assert d["status"] == "reached_goal", d["reason"]
    path = samples(d["segments"] + d["backup"])
    # Any sample more than a nanometre inside the polygon is an incursion.
    assert not path.intersects(Polygon(zone).buffer(-1e-9)), "the path enters the zone"


def test_a_non_convex_zone_is_refused_naming_it() -> None:
    dart = [[40, 40], [60, 40], [45, 45], [40, 60]]
    with pytest.raises(uavplan.InvalidInputError) as e:
        uavplan.plan_mission({"start": [0, 0], "goal": [100, 100], "no_fly_zones": [{"vertices": dart}]})
    assert e.value.field == "no_fly_zones[0].vertices"


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(api_key=None))) as c:
        yield c


def test_the_service_plans_round_a_zone_and_answers_422_for_a_bad_one(client: TestClient) -> None:
    square = [[40, 40], [60, 40], [60, 60], [40, 60]]
    body = {"start": [0, 0], "goal": [100, 100], "no_fly_zones": [{"vertices": square}]}
    r = client.post("/missions", json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["status"] == "reached_goal"
    assert not samples(d["segments"]).intersects(Polygon(square).buffer(-1e-9))
    window = {"state": {"position": [0, 0]}, "goal": [100, 100], "no_fly_zones": [{"vertices": square}]}
    assert client.post("/plan", json=window).status_code == 200
    bad = client.post("/missions", json={**body, "no_fly_zones": [{"vertices": [[0, 0], [1, 1]]}]})
    assert bad.status_code == 422
    assert "no_fly_zones" in bad.text


def test_a_zone_too_vast_for_the_guide_is_flown_round_without_one() -> None:
    """A zone 2,000 km tall beside the path would take the guide's cover hundreds of thousands of
    discs (it once ran minutes past a 300 ms budget, holding a solver slot, found by schemathesis).
    The cover is refused at once, the service plans without a guide within the budget instead of
    answering 503, and the flown path stays outside the zone."""
    vast = [[200, -1e6], [1e6, -1e6], [1e6, 1e6], [200, 1e6]]
    with TestClient(create_app(Settings(max_time_budget_ms=300, max_mission_budget_ms=3000))) as c:
        window = {"state": {"position": [0, 0]}, "goal": [100, 100], "no_fly_zones": [{"vertices": vast}]}
        r = c.post("/plan", json={**window, "time_budget_ms": 300})
        assert r.status_code == 200 and r.json()["status"] == "ok", r.text
        body = {
            "start": [0, 0],
            "goal": [100, 100],
            "no_fly_zones": [{"vertices": vast}],
            "time_budget_ms": 3000,
        }
        r = c.post("/missions", json=body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["status"] == "reached_goal", d["status"]
    assert not samples(d["segments"]).intersects(Polygon(vast).buffer(-1e-9))
