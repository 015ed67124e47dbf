"""Request bodies parsed and validated on a worker thread, never on the event loop.

FastAPI parses and validates a declared body model on the event loop. A mission over a few
thousand obstacles takes tens of milliseconds there, and a burst of such requests would queue
``/healthz`` and ``/readyz`` behind every one of them. So the planning routes declare their body
to the OpenAPI document only (:func:`documented`, with the model's schema registered by
:func:`register_schemas`) and read it with :func:`parsed`. That does what FastAPI does, on a
thread: the body is JSON when its content type says so (a missing or other type is validated as
bytes, and refused), then it is validated in Python mode, like FastAPI. Its errors are the same
:class:`RequestValidationError`, located under ``body``, so they are answered as every other 422.
"""

from __future__ import annotations

import email.message
import json
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import anyio.to_thread
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError
from pydantic.json_schema import models_json_schema

Model = TypeVar("Model", bound=BaseModel)

REF_TEMPLATE = "#/components/schemas/{model}"


async def parsed(request: Request, model: type[Model]) -> Model:
    """The request's body as ``model``, parsed and validated on a worker thread."""
    raw = await request.body()
    return await anyio.to_thread.run_sync(_validated, model, raw, request.headers.get("content-type"))


def _validated(model: type[Model], raw: bytes, content_type: str | None) -> Model:
    if not raw:
        raise RequestValidationError([{"type": "missing", "loc": ("body",), "msg": "Field required"}])
    value: Any = raw
    if _is_json(content_type):
        try:
            value = json.loads(raw)
        except json.JSONDecodeError as e:
            error = {"type": "json_invalid", "loc": ("body", e.pos), "msg": "JSON decode error"}
            raise RequestValidationError([{**error, "ctx": {"error": e.msg}}]) from None
        except UnicodeDecodeError as e:
            error = {"type": "json_invalid", "loc": ("body",), "msg": "JSON decode error"}
            raise RequestValidationError([{**error, "ctx": {"error": str(e)}}]) from None
    try:
        return model.model_validate(value)
    except ValidationError as e:
        errors = [{**err, "loc": ("body", *err["loc"])} for err in e.errors()]
        raise RequestValidationError(errors) from None


def _is_json(content_type: str | None) -> bool:
    if not content_type:
        return False
    message = email.message.Message()
    message["content-type"] = content_type
    subtype = message.get_content_subtype()
    return message.get_content_maintype() == "application" and (
        subtype == "json" or subtype.endswith("+json")
    )


def documented(model: type[BaseModel], examples: dict[str, Any] | None = None) -> dict[str, Any]:
    """A route's ``openapi_extra``: a required JSON body of ``model`` (and its examples), as
    FastAPI would document a declared body parameter."""
    content: dict[str, Any] = {"schema": {"$ref": REF_TEMPLATE.format(model=model.__name__)}}
    if examples:
        content["examples"] = examples
    return {"requestBody": {"content": {"application/json": content}, "required": True}}


def register_schemas(app: FastAPI, models: Sequence[type[BaseModel]]) -> None:
    """Adds ``models`` (and the models they use) to the app's OpenAPI components, which FastAPI
    fills only from declared parameters and responses."""
    generate: Callable[[], dict[str, Any]] = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        document = generate()
        _, top = models_json_schema([(m, "validation") for m in models], ref_template=REF_TEMPLATE)
        schemas = document.setdefault("components", {}).setdefault("schemas", {})
        for name, schema in top.get("$defs", {}).items():
            schemas.setdefault(name, schema)
        document["components"]["schemas"] = dict(sorted(schemas.items()))
        return document

    app.openapi = openapi  # type: ignore[method-assign]
