"""The service's settings have one source, the ``Settings`` class: the table in docs/guide.md
is what ``python -m uavplan.service.settings docs/guide.md`` renders from it, and every setting
is documented there."""

from __future__ import annotations

from pathlib import Path

from uavplan.service import settings

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide.md"


def test_the_guides_settings_table_is_rendered_from_the_settings_class() -> None:
    text = GUIDE.read_text()
    assert settings.START in text and settings.END in text
    assert settings.rendered(text) == text, "run: python -m uavplan.service.settings docs/guide.md"


def test_every_setting_has_a_description_and_a_row() -> None:
    table = settings.table()
    for name, info in settings.Settings.model_fields.items():
        assert info.description, f"{name} has no description"
        assert f"| `UAVPLAN_{name.upper()}` |" in table
