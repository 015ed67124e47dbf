"""One source of truth for settings: the service's request models are checked
field by field (every field, its default and its bounds) against the core's
own documents and bounds table, as ``uavplan.defaults()`` reports them."""

from __future__ import annotations

from typing import Any

import annotated_types as at
import pytest
import uavplan
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from uavplan.service import schemas

CORE = uavplan.defaults()
BOUNDS = {b["field"]: b for b in CORE["bounds"]}

#: Fields the caller always sends (the core's document holds placeholders).
REQUIRED = {"state", "goal"}
#: Service-only fields: the HTTP edge's own options, not planner settings.
#: The geographic fields are made local before the core sees the document (uavplan.airspace.document).
SERVICE_ONLY = {"samples_hz", "mode", "origin", "start_time", "altitude"}
#: Where the service is stricter than the core, and why. Every other bound must equal the core's.
SERVICE_TIGHTER_MIN = {
    # Mission times up to COORD_BOUND must still tell a segment's start from its end.
    "limits.segment_time": (schemas.MIN_SEGMENT_TIME, False),
}
#: The service caps sizes the core leaves unbounded, so that no request is unbounded work.
SIZE_CAP = schemas.COORD_BOUND
#: Bounds of a window request's own fields, which a scenario does not have.
WINDOW_ONLY = {"resume_rescue_after"}


def _constraints(info: FieldInfo) -> dict[str, float]:
    found: dict[str, float] = {}
    for m in info.metadata:
        for name in ("gt", "ge", "lt", "le"):
            if isinstance(m, getattr(at, name.capitalize())):
                found[name] = float(getattr(m, name))
    # Constraints may sit on the alias inside an Optional (``PositiveLength | None``).
    for arg in getattr(info.annotation, "__args__", ()) or ():
        for m in getattr(arg, "__metadata__", ()):
            for inner in getattr(m, "metadata", [m]):
                for name in ("gt", "ge", "lt", "le"):
                    if isinstance(inner, getattr(at, name.capitalize())):
                        found[name] = float(getattr(inner, name))
    return found


def _default(info: FieldInfo) -> Any:
    value = info.get_default(call_default_factory=True)
    return value.model_dump() if isinstance(value, BaseModel) else value


def _core_field(path: str) -> str:
    """The bounds table names the scenario's settings; the window request calls m ``segments``."""
    return {"segments": "segments_per_window"}.get(path, path)


MODELS: list[tuple[str, type[BaseModel], dict[str, Any], str]] = [
    ("window request", schemas.PlanRequest, CORE["window_request"], ""),
    ("scenario", schemas.Scenario, CORE["scenario"], ""),
    ("limits", schemas.Limits, CORE["limits"], "limits."),
    ("aircraft", schemas.Aircraft, CORE["aircraft"], "aircraft."),
]


@pytest.mark.parametrize(("name", "model", "core", "prefix"), MODELS, ids=[m[0] for m in MODELS])
def test_every_field_exists_in_both_with_the_cores_default(
    name: str, model: type[BaseModel], core: dict[str, Any], prefix: str
) -> None:
    service_fields = set(model.model_fields) - SERVICE_ONLY - {"time_budget_ms"}
    core_fields = set(core) - {"time_budget_ms"}
    assert service_fields == core_fields, f"{name}: fields differ"
    for field in sorted(core_fields - REQUIRED - {"start", "goal"}):
        info = model.model_fields[field]
        service, expected = _default(info), core[field]
        if isinstance(service, tuple):
            service = list(service)
        assert service == expected, f"{name}.{field}: service default {service!r}, core {expected!r}"


def test_every_core_bound_is_the_services_bound() -> None:
    checked = set()
    owners = {"limits.": schemas.Limits, "aircraft.": schemas.Aircraft}
    for path, bound in BOUNDS.items():
        prefix = next((p for p in owners if path.startswith(p)), "")
        if prefix:
            models: list[type[BaseModel]] = [owners[prefix]]
        elif path in WINDOW_ONLY:
            models = [schemas.PlanRequest]
        else:
            models = [schemas.PlanRequest, schemas.Scenario]
        for model in models:
            name = path.removeprefix(prefix)
            if model is schemas.PlanRequest and name == "segments_per_window":
                name = "segments"
            got = _constraints(model.model_fields[name])
            want_min = SERVICE_TIGHTER_MIN.get(path, (bound["min"], bound["min_exclusive"]))
            if want_min[0] is None:
                assert "gt" not in got and "ge" not in got, path
            else:
                key = "gt" if want_min[1] else "ge"
                assert got.get(key) == pytest.approx(want_min[0]), (model.__name__, path, got, bound)
            want_max = bound["max"] if bound["max"] is not None else SIZE_CAP
            assert got.get("le") == pytest.approx(want_max), (model.__name__, path, got, bound)
            checked.add(path)
    assert checked == set(BOUNDS)


def test_the_bounds_table_is_what_the_core_enforces() -> None:
    """Each bound, one step past it, is refused by the core naming the bound's field."""
    base: dict[str, Any] = {"state": {"position": [0.0, 0.0]}, "goal": [100.0, 100.0]}
    for path, bound in BOUNDS.items():
        for value in _just_outside(bound):
            doc = _with(base, _core_field(path) if path != "segments_per_window" else "segments", value)
            with pytest.raises(uavplan.InvalidInputError) as e:
                uavplan.Planner().plan_window(doc)
            want = path if path != "segments_per_window" else "segments_per_window"
            assert e.value.field == want, (path, value, e.value.field, e.value.reason)


def _just_outside(bound: dict[str, Any]) -> list[float]:
    out = []
    is_count = bound["field"] in ("segments_per_window", "viability_tail", "resume_rescue_after")
    if bound["min"] is not None:
        lo = bound["min"]
        if is_count:
            if lo > 0:
                out.append(int(lo) - 1)
        else:
            out.append(lo if bound["min_exclusive"] else lo - 1e-6)
    if bound["max"] is not None:
        hi = bound["max"]
        out.append(int(hi) + 1 if is_count else hi + 1e-6)
    return out


def _with(doc: dict[str, Any], path: str, value: float) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    head, _, leaf = path.rpartition(".")
    target = out.setdefault(head, {}) if head else out
    target[leaf] = value
    if path == "limits.max_length" and value <= 10.0:
        target["min_length"] = value / 2 if value > 0 else 1.0
    return out


def test_the_backup_settings_are_among_those_checked() -> None:
    """The backup settings (issue 17) are in both documents with the core's defaults and bounds, so
    the checks above cover them; and the service refuses one step past each bound, naming it."""
    from pydantic import ValidationError

    window = set(schemas.PlanRequest.model_fields) & set(CORE["window_request"])
    assert {"backup", "hold_horizon", "warm_start_backup"} <= window
    assert {"backup", "hold_horizon"} <= set(schemas.Scenario.model_fields) & set(CORE["scenario"])
    assert CORE["window_request"]["warm_start_backup"] is None
    assert schemas.PlanRequest.model_fields["hold_horizon"].default == CORE["hold_horizon"]
    assert schemas.Scenario.model_fields["backup"].default is CORE["backup"] is True
    bound = BOUNDS["hold_horizon"]
    for value in _just_outside(bound):
        for model, doc in (
            (schemas.PlanRequest, {"state": {"position": [0.0, 0.0]}, "goal": [1.0, 1.0]}),
            (schemas.Scenario, {}),
        ):
            with pytest.raises(ValidationError) as e:
                model.model_validate({**doc, "hold_horizon": value})
            assert [err["loc"] for err in e.value.errors()] == [("hold_horizon",)], (model, value)
