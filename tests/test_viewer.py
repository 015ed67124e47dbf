"""The viewer page in a real headless Chromium (Debian's ``chromium``), driven by Playwright.

A uvicorn on 127.0.0.1 (a free port) serves :func:`uavplan.service.app.create_app` with
:func:`uavplan.service.viewer.mount_viewer`. The test loads ``GET /``, picks a seed, checks that
the page's field is the planner's generator's for that seed (``uavplan.scenarios``), clicks
"Plan mission", checks that the path and the metrics appear, steps through the windows
(buttons and keyboard), checks that an API error is shown plainly, and saves screenshots to
``tests/artifacts/`` (``viewer.png``: the whole page; ``viewer-figure.png``: the plot only).

Skipped, with the reason, when Playwright for Python or ``/usr/bin/chromium`` is missing.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from uavplan import scenarios

CHROMIUM = Path(os.environ.get("UAVPLAN_CHROMIUM", "/usr/bin/chromium"))
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
SEED = "4"
START_TIMEOUT_S = 30.0
TIMEOUT_MS = 30_000

sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright for Python is not installed")
if not CHROMIUM.is_file():
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)", allow_module_level=True)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """A uvicorn serving the service with the viewer; always terminated."""
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAVPLAN_")}
    cmd = [
        sys.executable,
        "-m",
        "uvicorn",
        "uavplan.service.app:create_app",
        "--factory",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--log-level",
        "warning",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                out = proc.stdout.read().decode(errors="replace") if proc.stdout else ""
                pytest.fail(f"uvicorn exited with {proc.returncode}:\n{out}")
            try:
                with urllib.request.urlopen(base + "/healthz", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"uvicorn did not answer /healthz within {START_TIMEOUT_S} s")
            time.sleep(0.1)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        if proc.stdout:
            proc.stdout.close()


@pytest.fixture(scope="module")
def page(server: str) -> Iterator[object]:
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True, timeout=TIMEOUT_MS
        )
        try:
            context = browser.new_context(viewport={"width": 1600, "height": 920}, device_scale_factor=1)
            pg = context.new_page()
            pg.set_default_timeout(TIMEOUT_MS)
            errors: list[str] = []
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.goto(server + "/", wait_until="load")
            pg.wait_for_selector("body[data-ready='true']")
            pg.js_errors = errors  # type: ignore[attr-defined]
            yield pg
        finally:
            browser.close()


def _metric(pg: object, name: str) -> str:
    return pg.locator(f"td[data-m='{name}']").inner_text()  # type: ignore[attr-defined]


#: What the page draws of a scenario, and what must be the generator's.
FIELD_KEYS = ("name", "start", "goal", "static_obstacles", "dynamic_obstacles", "limits")


def _shown_field(pg: object) -> dict[str, object]:
    doc = pg.evaluate("() => window.uavplanViewer.state.scenario")  # type: ignore[attr-defined]
    return {k: doc[k] for k in FIELD_KEYS}


def _generated_field(doc: dict[str, object]) -> dict[str, object]:
    return {k: doc[k] for k in FIELD_KEYS}


def _new_scenario(pg: object, kind: str | None, seed: str | None = None) -> object:
    """Picks a scenario in the page (``None``: the kind it shows); returns the GET /scenarios
    request that "New scenario" made."""
    if kind is not None:
        pg.select_option("#scenario-kind", kind)  # type: ignore[attr-defined]
    if seed is not None:
        pg.fill("#seed", seed)  # type: ignore[attr-defined]
    wanted = lambda req: req.method == "GET" and "/scenarios/" in req.url  # noqa: E731
    with pg.expect_request(wanted) as request:  # type: ignore[attr-defined]
        pg.get_by_role("button", name="New scenario").click()  # type: ignore[attr-defined]
    return request.value


def test_plan_step_and_screenshot(page: object) -> None:
    pg = page
    expect = sync_api.expect
    expect(pg).to_have_title("uavplan viewer")
    # a random field from a seed: the planner's generator's, drawn circle for circle
    request = _new_scenario(pg, "random", SEED)
    assert "/scenarios/paper?" in request.url and f"seed={SEED}" in request.url
    generated = scenarios.paper_random(int(SEED))
    expect(pg.locator("#status")).to_contain_text(f"“{generated['name']}”")
    assert _shown_field(pg) == _generated_field(generated)
    expect(pg.locator("#plot circle[data-kind='static']")).to_have_count(len(generated["static_obstacles"]))
    pg.select_option("#objective", "length")
    pg.check("#full-knowledge")

    # The waits below bound the planning; no wall-clock assertion on top.
    pg.get_by_role("button", name="Plan mission").click()
    pg.wait_for_selector("body[data-planned='true']", timeout=120_000)
    expect(pg.locator("#plan")).to_be_enabled(timeout=120_000)

    expect(pg.locator("#error")).to_be_hidden()
    expect(pg.locator("#status")).to_contain_text("reached goal")
    segments = int(_metric(pg, "segments"))
    assert segments > 0
    expect(pg.locator("#plot path.seg")).to_have_count(segments)
    assert re.fullmatch(r"\d+\.\d\s?m", _metric(pg, "length")), _metric(pg, "length")
    assert re.fullmatch(r"\d+\.\d\s?s", _metric(pg, "time"))
    assert re.fullmatch(r"\d+\s?J", _metric(pg, "energy"))
    assert re.fullmatch(r"\d+\.\d\d\s?m", _metric(pg, "min_clearance"))
    expect(pg.locator("td[data-fk='length']")).to_have_text(re.compile(r"\d+\.\d\s?m"))
    expect(pg.locator("#plot path.fk-path")).to_have_count(1)
    # the path is coloured by speed: every segment's stroke is a cividis colour
    stroke = pg.locator("#plot path.seg").first.get_attribute("stroke")
    assert stroke and stroke.startswith("rgb(")
    windows = pg.locator("#bars rect.bar").count()
    assert windows >= segments

    # step through the windows: buttons, then keyboard
    pg.get_by_role("button", name="First window").click()
    expect(pg.locator("#step-label")).to_have_text(re.compile(rf"window 1 / {windows}\b"))
    expect(pg.locator("#plot path.lookahead")).to_have_count(1)
    assert pg.locator("#plot path.seg").count() == 1
    nxt = pg.get_by_role("button", name="Next window")
    for k in range(2, min(windows, 5) + 1):
        nxt.click()
        expect(pg.locator("#step-label")).to_have_text(re.compile(rf"window {k} / {windows}\b"))
        expect(pg.locator("#plot path.seg")).to_have_count(k)
        expect(pg.locator("#plot path.lookahead")).to_have_count(1)
        assert pg.locator("[data-w='wall']").inner_text().endswith("ms")
        assert pg.locator("#bars rect.bar.current").count() == 1
    pg.locator("header").click()
    pg.keyboard.press("ArrowRight")
    expect(pg.locator("#step-label")).to_have_text(re.compile(rf"window {min(windows, 5) + 1} / {windows}\b"))
    pg.get_by_role("button", name="Previous window").click()

    ARTIFACTS.mkdir(exist_ok=True)
    # a mid-mission window: committed path so far, the look-ahead, the field of view
    pg.locator("#plot").screenshot(path=str(ARTIFACTS / "viewer-window.png"))
    pg.locator("header").click()  # no focus ring in the screenshot
    pg.keyboard.press("End")
    expect(pg.locator("#step-label")).to_contain_text("whole mission")
    expect(pg.locator("#plot path.seg")).to_have_count(segments)
    pg.screenshot(path=str(ARTIFACTS / "viewer.png"), full_page=True)
    pg.locator("#plot").screenshot(path=str(ARTIFACTS / "viewer-figure.png"))
    assert (ARTIFACTS / "viewer.png").stat().st_size > 10_000
    assert not pg.js_errors, pg.js_errors  # type: ignore[attr-defined]


def test_dense_field_and_a_bad_seed(page: object) -> None:
    pg = page
    expect = sync_api.expect
    request = _new_scenario(pg, "dense", "2")
    assert "/scenarios/dense?" in request.url
    generated = scenarios.dense(2)
    expect(pg.locator("#status")).to_contain_text(f"“{generated['name']}”")
    assert _shown_field(pg) == _generated_field(generated)
    expect(pg.locator("#plot circle[data-kind='static']")).to_have_count(len(generated["static_obstacles"]))
    # a seed the generator refuses: the service's 422 is shown, naming the seed; the field stays
    _new_scenario(pg, None, "-3")
    err = pg.locator("#error")
    expect(err).to_be_visible()
    expect(err).to_contain_text("422")
    expect(err).to_contain_text("seed")
    assert _shown_field(pg) == _generated_field(generated)
    pg.fill("#seed", SEED)
    assert not pg.js_errors, pg.js_errors  # type: ignore[attr-defined]


def test_moving_obstacles_and_api_error(page: object) -> None:
    pg = page
    expect = sync_api.expect
    pg.select_option("#scenario-kind", "fig10-paper")
    expect(pg.locator("#plot circle[data-kind='dynamic']")).to_have_count(2)
    expect(pg.locator("#status")).to_contain_text("figure10-paper")
    assert _shown_field(pg) == _generated_field(scenarios.figure10("paper"))
    pg.get_by_role("button", name="Plan mission").click()
    pg.wait_for_selector("body[data-planned='true']", timeout=120_000)
    expect(pg.locator("#plan")).to_be_enabled(timeout=120_000)
    expect(pg.locator("#error")).to_be_hidden()
    assert pg.locator("#plot path.seg").count() > 0
    assert pg.locator("#plot circle.ghost").count() > 2
    ARTIFACTS.mkdir(exist_ok=True)
    pg.locator("#plot").screenshot(path=str(ARTIFACTS / "viewer-figure10.png"))

    # an invalid request: the API's 422 is shown plainly, field and reason
    pg.fill("#segments", "99")
    pg.locator("#segments").dispatch_event("change")
    pg.get_by_role("button", name="Plan mission").click()
    err = pg.locator("#error")
    expect(err).to_be_visible()
    expect(err).to_contain_text("422")
    expect(err).to_contain_text("segments_per_window")
    expect(pg.locator("body")).to_have_attribute("data-planned", "false")
    pg.fill("#segments", "3")
    pg.locator("#segments").dispatch_event("change")
    assert not pg.js_errors, pg.js_errors  # type: ignore[attr-defined]


def test_guidance_select_reaches_the_requests(page: object) -> None:
    pg = page
    expect = sync_api.expect
    options = pg.locator("#guidance option")
    assert options.evaluate_all("os => os.map(o => o.value)") == ["paper", "shortest_path"]
    _new_scenario(pg, "random", SEED)
    expect(pg.locator("#status")).to_contain_text(f"paper_random-{SEED}")
    pg.uncheck("#full-knowledge")
    pg.select_option("#guidance", "shortest_path")

    def is_post(path: str):
        return lambda req: req.method == "POST" and req.url.endswith(path)

    with pg.expect_request(is_post("/missions")) as mission:
        pg.get_by_role("button", name="Plan mission").click()
    assert mission.value.post_data_json["guidance"] == "shortest_path"
    pg.wait_for_selector("body[data-planned='true']", timeout=120_000)
    expect(pg.locator("#error")).to_be_hidden()
    # the look-ahead of a window is a POST /plan with the same guidance
    with pg.expect_request(is_post("/plan")) as window:
        pg.get_by_role("button", name="First window").click()
    assert window.value.post_data_json["guidance"] == "shortest_path"
    pg.select_option("#guidance", "paper")
    assert not pg.js_errors, pg.js_errors  # type: ignore[attr-defined]


def test_backups_are_drawn_dashed(page: object) -> None:
    """A goal inside a ring: the mission holds, and the backup it is left on is drawn dashed for the
    whole mission; each window's look-ahead is drawn with its own backup. A mission that arrives
    draws none (it is left on nothing)."""
    pg = page
    expect = sync_api.expect
    ring = [
        {
            "center": [100 + 12 * math.cos(2 * math.pi * k / 24), 100 + 12 * math.sin(2 * math.pi * k / 24)],
            "radius": 3.0,
        }
        for k in range(24)
    ]
    doc = {"name": "goal-in-a-ring", "start": [0.0, 0.0], "goal": [100.0, 100.0], "static_obstacles": ring}
    pg.set_input_files(  # type: ignore[attr-defined]
        "#load",
        files=[{"name": "ring.json", "mimeType": "application/json", "buffer": json.dumps(doc).encode()}],
    )
    expect(pg.locator("#status")).to_contain_text("goal-in-a-ring")
    pg.uncheck("#full-knowledge")
    with pg.expect_request(lambda req: req.method == "POST" and req.url.endswith("/missions")) as mission:
        pg.get_by_role("button", name="Plan mission").click()
    assert mission.value.post_data_json["static_obstacles"] == ring
    pg.wait_for_selector("body[data-planned='true']", timeout=120_000)
    expect(pg.locator("#error")).to_be_hidden()
    expect(pg.locator("#status")).to_contain_text("holding")
    expect(pg.locator("#status")).to_contain_text("no progress")
    pg.locator("header").click()
    pg.keyboard.press("End")
    expect(pg.locator("#step-label")).to_contain_text("whole mission")
    expect(pg.locator("#plot path.backup")).to_have_count(1)
    expect(pg.locator(".legend")).to_contain_text("backup it is left on")
    result = pg.evaluate("() => window.uavplanViewer.state.result")  # type: ignore[attr-defined]
    assert result["status"] == "holding" and len(result["backup"]) >= result["backup_lap"] >= 3
    # The dashed path is the backup: one move, then a quadratic per segment of it.
    d = pg.locator("#plot path.backup").get_attribute("d")
    assert d is not None and d.count("Q") == len(result["backup"])
    # A window: its look-ahead, and the look-ahead's own backup, each dashed.
    pg.get_by_role("button", name="First window").click()
    expect(pg.locator("#plot path.lookahead")).to_have_count(1)
    expect(pg.locator("#plot path.backup")).to_have_count(1)
    expect(pg.locator(".legend")).to_contain_text("backup of the look-ahead")
    ARTIFACTS.mkdir(exist_ok=True)
    pg.locator("#plot").screenshot(path=str(ARTIFACTS / "viewer-backup.png"))
    # A mission that arrives is left on nothing: no backup in the whole-mission view.
    _new_scenario(pg, "random", SEED)
    pg.get_by_role("button", name="Plan mission").click()
    pg.wait_for_selector("body[data-planned='true']", timeout=120_000)
    expect(pg.locator("#status")).to_contain_text("reached goal")
    pg.locator("header").click()
    pg.keyboard.press("End")
    expect(pg.locator("#step-label")).to_contain_text("whole mission")
    expect(pg.locator("#plot path.backup")).to_have_count(0)
    assert not pg.js_errors, pg.js_errors  # type: ignore[attr-defined]


def test_fleet_page_plays_a_fleet_mission(page: object, server: str) -> None:
    # Last in this file: it leaves the single-aircraft page.
    pg = page
    pg.goto(server + "/fleet", wait_until="load")  # type: ignore[attr-defined]
    pg.fill("#fleet-size", "6")  # type: ignore[attr-defined]
    pg.click("#plan")  # type: ignore[attr-defined]
    pg.wait_for_selector("#status:has-text('arrived')")  # type: ignore[attr-defined]
    assert pg.locator("g.aircraft").count() == 6  # type: ignore[attr-defined]
    assert pg.locator("path.flown").count() == 6  # type: ignore[attr-defined]
    label = pg.locator("text.closest-label").text_content() or ""  # type: ignore[attr-defined]
    distance = float(label.split(" m")[0])
    assert distance >= 10.0 - 1e-3
    assert pg.locator("#status").inner_text() == "6 of 6 arrived."  # type: ignore[attr-defined]

    def positions() -> list[tuple[float, float]]:
        dots = pg.locator("circle.position")  # type: ignore[attr-defined]
        return [(float(d.get_attribute("data-x")), float(d.get_attribute("data-y"))) for d in dots.all()]

    at_start = positions()
    slider_max = float(pg.get_attribute("#time", "max"))  # type: ignore[attr-defined]
    pg.evaluate(  # type: ignore[attr-defined]
        "(t) => { const s = document.getElementById('time'); s.value = String(t);"
        " s.dispatchEvent(new Event('input')); }",
        slider_max / 2,
    )
    midway = positions()
    assert len(at_start) == len(midway) == 6
    assert any(math.dist(a, b) > 1.0 for a, b in zip(at_start, midway, strict=True))  # they moved
    for i in range(6):
        for j in range(i + 1, 6):
            assert math.dist(midway[i], midway[j]) >= 10.0 - 1e-6
    ARTIFACTS.mkdir(exist_ok=True)
    pg.locator("#plot-wrap").screenshot(path=str(ARTIFACTS / "fleet.png"))  # type: ignore[attr-defined]
    assert not pg.js_errors  # type: ignore[attr-defined]
