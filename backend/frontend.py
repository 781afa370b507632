"""The dashboard: the static files of ``frontend/`` at ``/``, and Plotly.js from the plotly
package (no CDN: the development machines and many lab clusters are offline).

The routes of the API are included first, so ``/api/v1/...``, ``/docs`` and ``/openapi.json``
are never shadowed by a file, and the files never answer for a path under the API's prefix:
a wrong method on an API path gets the API's 405 (with its real ``Allow``), an unknown API path
the API's 404, both in the API's error shape."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.routing import Match, Mount
from starlette.types import Scope

from .settings import API_PREFIX

PLOTLY_PATH = "/vendor/plotly.min.js"


def plotly_bundle() -> Path:
    """The plotly.min.js that the ``plotly`` Python package ships (MIT licence)."""
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def mount_dashboard(app: FastAPI, directory: Path) -> None:
    bundle = plotly_bundle()

    @app.get(PLOTLY_PATH, include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(bundle, media_type="text/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})

    app.router.routes.append(_DashboardMount("/", app=StaticFiles(directory=directory,
                                                                  html=True),
                                             name="dashboard"))


class _DashboardMount(Mount):
    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        path = scope.get("path", "")
        if path == API_PREFIX or path.startswith(API_PREFIX + "/"):
            return Match.NONE, {}
        return super().matches(scope)
