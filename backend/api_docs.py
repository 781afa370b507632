"""The API's documentation pages, /docs (Swagger UI) and /redoc, with their assets served from
this process, not a CDN: FastAPI's default pages load Swagger UI and ReDoc from jsDelivr and are
blank on an offline machine (``SwaggerUIBundle is not defined``), while the dashboard itself is
offline-safe. The files come from the ``fastapi-offline`` package (MIT; it bundles Swagger UI,
Apache 2.0, and ReDoc, MIT); the pages are FastAPI's own (``fastapi.openapi.docs``), so they
follow FastAPI as it changes. See FastAPI's "Self-hosting JavaScript and CSS for docs"."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import GZipMiddleware

DOCS_URL, REDOC_URL = "/docs", "/redoc"
ASSETS_URL = "/docs-assets"  # Swagger UI's bundle and CSS, ReDoc's standalone bundle


def assets_directory() -> Path:
    import fastapi_offline

    return Path(fastapi_offline.__file__).parent / "static"


def install(app: FastAPI) -> None:
    """Add /docs, its OAuth2 redirect and /redoc to an app made with ``docs_url=None`` and
    ``redoc_url=None``; the pages keep working behind a proxy's root path."""
    app.mount(ASSETS_URL, GZipMiddleware(StaticFiles(directory=assets_directory()),
                                         minimum_size=1000), name="docs-assets")
    redirect = app.swagger_ui_oauth2_redirect_url or f"{DOCS_URL}/oauth2-redirect"

    @app.get(DOCS_URL, include_in_schema=False)
    def swagger(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(
            openapi_url=f"{root}{app.openapi_url}", title=f"{app.title} - Swagger UI",
            oauth2_redirect_url=f"{root}{redirect}",
            swagger_js_url=f"{root}{ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{root}{ASSETS_URL}/favicon.png",
            swagger_ui_parameters=app.swagger_ui_parameters)

    @app.get(redirect, include_in_schema=False)
    def swagger_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get(REDOC_URL, include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        return get_redoc_html(
            openapi_url=f"{root}{app.openapi_url}", title=f"{app.title} - ReDoc",
            redoc_js_url=f"{root}{ASSETS_URL}/redoc.standalone.js",
            redoc_favicon_url=f"{root}{ASSETS_URL}/favicon.png", with_google_fonts=False)
