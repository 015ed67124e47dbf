"""The viewer pages: ``GET /`` (one aircraft), ``GET /fleet`` (a fleet mission) and ``/static/*``,
served from this package (no build step, no CDN).

Call :func:`mount_viewer` on an application made by
:func:`uavplan.service.app.create_app`::

    from uavplan.service.viewer import mount_viewer

    mount_viewer(app)

The page (``static/index.html``, ``viewer.js``, ``viewer.css``) talks to the
service's own ``GET /scenarios/{kind}`` (its fields are the planner's), ``POST
/missions`` and ``POST /plan``; the fleet page (``fleet.html``, ``fleet.js``) to ``POST /fleet/missions``.
They have no other backend.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.responses import Response
from starlette.types import Scope

#: The page's files, inside the installed package.
STATIC_DIR = Path(__file__).resolve().with_name("static")

#: Sent with the page and its files: it loads only its own script and style (no inline code,
#: no CDN) and talks only to this service; it may not be framed, sniffed or sent a referrer.
SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
    ),
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cross-Origin-Opener-Policy": "same-origin",
}


class _ViewerFiles(StaticFiles):
    """The viewer's static files, with its security headers."""

    async def get_response(self, path: str, scope: Scope) -> Response:
        response = await super().get_response(path, scope)
        response.headers.update(SECURITY_HEADERS)
        return response


def mount_viewer(app: FastAPI) -> FastAPI:
    """Serve the viewer at ``GET /`` and its files under ``/static``; returns ``app``.

    Idempotent: a second call on the same application changes nothing.
    """
    if getattr(app.state, "viewer_mounted", False):
        return app
    app.state.viewer_mounted = True
    index = STATIC_DIR / "index.html"

    async def viewer_page() -> FileResponse:
        return FileResponse(
            index, media_type="text/html", headers={"Cache-Control": "no-cache", **SECURITY_HEADERS}
        )

    async def fleet_page() -> FileResponse:
        return FileResponse(
            STATIC_DIR / "fleet.html",
            media_type="text/html",
            headers={"Cache-Control": "no-cache", **SECURITY_HEADERS},
        )

    app.add_api_route("/", viewer_page, methods=["GET"], include_in_schema=False)
    app.add_api_route("/fleet", fleet_page, methods=["GET"], include_in_schema=False)
    app.mount("/static", _ViewerFiles(directory=STATIC_DIR), name="static")
    return app
