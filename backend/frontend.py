"""The dashboard: the static files of ``frontend/`` at ``/``, and Plotly.js from the plotly
package (no CDN: the development machines and many lab clusters are offline).

The routes of the API are included first, so ``/api/v1/...``, ``/docs`` and ``/openapi.json``
are never shadowed by a file, and the files never answer for a path under the API's prefix:
a wrong method on an API path gets the API's 405 (with its real ``Allow``), an unknown API path
the API's 404, both in the API's error shape.

A cold load was 5 MB, 4.8 of them plotly.min.js, uncompressed. The dashboard's files now go out
gzipped (Starlette's GZipMiddleware on the dashboard's mount only: the API's responses and its
event streams are left as they are) and with ``Cache-Control: no-cache`` beside their ETag: a
browser keeps them and revalidates each (a 304 when unchanged), so an upgrade is seen at the
next reload. Plotly is compressed once per process, at its first request, and cached for a day
under an ETag of its version."""

from __future__ import annotations

import functools
import gzip
from pathlib import Path

from fastapi import FastAPI, Request, Response
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import GZipMiddleware
from starlette.routing import Match, Mount
from starlette.types import Scope

from .settings import API_PREFIX

PLOTLY_PATH = "/vendor/plotly.min.js"


def plotly_bundle() -> Path:
    """The plotly.min.js that the ``plotly`` Python package ships (MIT licence)."""
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


@functools.cache
def _gzipped(path: Path) -> bytes:
    return gzip.compress(path.read_bytes(), compresslevel=9, mtime=0)


def mount_dashboard(app: FastAPI, directory: Path) -> None:
    import plotly

    bundle = plotly_bundle()
    etag = f'"plotly-{plotly.__version__}"'

    @app.get(PLOTLY_PATH, include_in_schema=False)
    def plotly_js(request: Request) -> Response:
        headers = {"Cache-Control": "public, max-age=86400", "ETag": etag,
                   "Vary": "Accept-Encoding"}
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        if "gzip" in request.headers.get("accept-encoding", ""):
            return Response(_gzipped(bundle), media_type="text/javascript",
                            headers={**headers, "Content-Encoding": "gzip"})
        return FileResponse(bundle, media_type="text/javascript", headers=headers)

    files = GZipMiddleware(_RevalidatedFiles(directory=directory, html=True), minimum_size=1000)
    app.router.routes.append(_DashboardMount("/", app=files, name="dashboard"))


class _RevalidatedFiles(StaticFiles):
    """Static files a browser may keep but must ask about each time (with their ETag)."""

    def file_response(self, *args, **kwargs) -> Response:
        response = super().file_response(*args, **kwargs)
        response.headers.setdefault("Cache-Control", "no-cache")
        return response


class _DashboardMount(Mount):
    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        path = scope.get("path", "")
        if path == API_PREFIX or path.startswith(API_PREFIX + "/"):
            return Match.NONE, {}
        return super().matches(scope)
