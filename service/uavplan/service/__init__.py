"""The HTTP service (FastAPI). Import ``uavplan.service.app`` for the app itself.

This package's ``__init__`` imports nothing heavy, so the CLI and the schemas
can be used without building the application.
"""

from __future__ import annotations

__all__ = ["create_app"]


def create_app(settings=None):  # type: ignore[no-untyped-def]
    """A new application; see :func:`uavplan.service.app.create_app`."""
    from uavplan.service.app import create_app as _create

    return _create(settings)
