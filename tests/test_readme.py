"""The README cannot rot: its one table of measured figures is what ``python -m bench render``
makes of the committed docs/benchmarks.json, and it stays short with its two set-up commands first."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bench.report import HEADLINE_END, HEADLINE_START, headline_table, readme_with_headline

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
RESULTS = json.loads((ROOT / "docs" / "benchmarks.json").read_text())


def test_headline_table_is_rendered_from_the_committed_json():
    assert README.count(HEADLINE_START) == 1 and README.count(HEADLINE_END) == 1
    assert headline_table(RESULTS) in README
    assert readme_with_headline(README, RESULTS) == README, (
        "the README's headline table differs from docs/benchmarks.json: run `python -m bench render`"
    )


FIGURE = re.compile(r"\d\s*(?:ms\b|req/s|×)")


def test_no_measured_figures_outside_the_table():
    # Timings, rates and speed-ups live in generated docs only; outside the rendered block the
    # README has none (a number followed by ms, req/s or ×).
    outside = README[: README.index(HEADLINE_START)] + README[README.index(HEADLINE_END) :]
    assert not FIGURE.findall(outside)


@pytest.mark.parametrize("path", ["docs/guide.md", "crates/planner/README.md"])
def test_hand_written_docs_hold_no_timings(path):
    text = (ROOT / path).read_text()
    assert not [line for line in text.splitlines() if FIGURE.search(line)]


def test_short_and_opens_with_the_two_set_up_commands():
    lines = README.splitlines()
    assert len(lines) <= 130
    blocks = re.findall(r"```bash\n(.*?)\n```", README, re.S)
    assert blocks[:2] == ["pip install . && uavplan plan", "bash .ci/provision && bash .ci/test"]
    assert README.index("```bash") < README.index("\n## ")
