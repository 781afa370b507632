"""The FastAPI application: routes under /api/v1, errors that name the field, size limits."""

from __future__ import annotations

import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from worker.evolution.config import entry_message
from worker.evolution.exceptions import EvolutionError
from worker.evolution.identity import engine_identity

from . import api_docs, api_player, crud
from .api import api_router, responses
from .changes import fan_out, redis_publisher
from .db import make_engine, session_factory
from .exceptions import BackendError, ConfigValidationError
from .feed import ChangeFeed
from .frontend import mount_dashboard
from .migrate import upgrade
from .settings import Settings, get_settings


def _location(loc: tuple | list) -> str:
    parts = [str(p) for p in loc]
    if parts and parts[0] in ("body", "query", "path", "header"):
        parts = parts[1:]
    return ".".join(parts) or "body"


def _errors(errors: list[dict], content_type: str = "application/json") -> list[dict]:
    return [_error(e, content_type) for e in errors]


def _error(e: dict, content_type: str) -> dict:
    """One of pydantic's request errors in the API's shape, said so that a person can act."""
    loc, message, kind = list(e.get("loc", ())), e.get("msg", "invalid"), e.get("type", "")
    if kind == "json_invalid":  # pydantic's loc is (body, character offset): not a field
        reason = (e.get("ctx") or {}).get("error")
        where = loc[-1] if loc and isinstance(loc[-1], int) else None
        return {"field": "body", "type": kind, "message": "malformed JSON"
                + (f" at character {where}" if where is not None else "")
                + (f": {reason}" if reason else "")}
    field = _location(loc)
    if field == "body" and kind in ("model_attributes_type", "dict_type") \
            and "json" not in content_type:
        message += (f" (the body was sent as {content_type or 'no Content-Type'}: send JSON "
                    "with Content-Type: application/json)")
    parts = [str(p) for p in loc]
    return {"field": field, "message": entry_message(parts, message), "type": kind}


# Where an HTTP error of Starlette's or FastAPI's own (not ours) is, by its status code.
HTTP_ERROR_FIELDS = {400: "body", 404: "path", 405: "method", 415: "body"}


def _http_errors(exc: StarletteHTTPException) -> list[dict]:
    """An HTTPException's detail in the API's one shape (a parse error is a plain string)."""
    detail = exc.detail
    if isinstance(detail, list) and all(isinstance(d, dict) and "field" in d for d in detail):
        return [{"field": d["field"], "message": str(d.get("message", "")),
                 "type": d.get("type", f"http_{exc.status_code}")} for d in detail]
    return [{"field": HTTP_ERROR_FIELDS.get(exc.status_code, "request"),
             "message": str(detail), "type": f"http_{exc.status_code}"}]


class ServerTiming:
    """Adds ``Server-Timing: app;dur=<ms>``: the time the app spent before its first byte."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()

        async def timed(message: Message) -> None:
            if message["type"] == "http.response.start":
                ms = (time.perf_counter() - start) * 1e3
                message["headers"] = [*message.get("headers", []),
                                      (b"server-timing", f"app;dur={ms:.2f}".encode())]
            await send(message)

        await self.app(scope, receive, timed)


class BodySizeLimit:
    """Refuse request bodies above the limit (413), whether or not they declare a length."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers", [])).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._too_large(send)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise _TooLarge
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLarge:
            await self._too_large(send)

    async def _too_large(self, send: Send) -> None:
        response = JSONResponse(status_code=413, content={"detail": [{
            "field": "body", "message": f"request body larger than {self.max_bytes} bytes",
            "type": "too_large"}]})
        await response({"type": "http"}, _empty_receive, send)


class _TooLarge(Exception):
    pass


async def _empty_receive() -> Message:
    return {"type": "http.request", "body": b"", "more_body": False}


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if settings.migrate_on_start:
            upgrade(settings.resolved_database_url)
        with app.state.sessions() as session:  # what worker hosts must match (crud/deployment)
            crud.record_head(session, engine_identity())
        api_player.rescue_dead_apis(app.state.sessions, settings)
        await app.state.feed.start()
        yield
        await app.state.feed.stop()
        app.state.engine.dispose()

    app = FastAPI(title="HNE Lab", version="0.1.0", lifespan=lifespan, docs_url=None,
                  redoc_url=None,
                  description="Deep neuroevolution runs, generations, elites and statistics.")
    app.state.settings = settings
    app.state.engine = make_engine(settings.resolved_database_url)
    # One change feed per process: this process's commits poke it, other processes' reach
    # it through Redis or Postgres (backend/feed.py).
    app.state.feed = feed = ChangeFeed(settings)
    publish = fan_out(feed.poke, redis_publisher(settings.redis_url)
                      if settings.redis_url else None)
    app.state.sessions = feed.sessions = session_factory(app.state.engine, publish)
    app.include_router(api_router)
    api_docs.install(app)  # /docs and /redoc, their assets served here (no CDN)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_request_bytes)
    app.add_middleware(ServerTiming)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(exc.headers or {})
        if exc.status_code == 405:  # Starlette names one route's methods; the path has more
            headers["Allow"] = ", ".join(responses.allowed_methods(app, request.url.path))
        return JSONResponse(status_code=exc.status_code, headers=headers or None,
                            content={"detail": _http_errors(exc)})

    @app.exception_handler(RequestValidationError)
    async def _invalid_request(request: Request, exc: RequestValidationError) -> JSONResponse:
        content_type = request.headers.get("content-type", "")
        return JSONResponse(status_code=422, content={"detail": _errors(list(exc.errors()),
                                                                        content_type)})

    @app.exception_handler(ConfigValidationError)
    async def _invalid_config(_request: Request, exc: ConfigValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": exc.errors})

    @app.exception_handler(BackendError)
    async def _backend_error(_request: Request, exc: BackendError) -> JSONResponse:
        return JSONResponse(status_code=exc.status_code, headers=exc.headers, content={
            "detail": [{"field": exc.field or "request", "message": exc.message,
                        "type": type(exc).__name__}]})

    @app.exception_handler(EvolutionError)
    async def _engine_error(_request: Request, exc: EvolutionError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": [{
            "field": "config", "message": str(exc), "type": type(exc).__name__}]})

    if settings.frontend_dir is not None and (settings.frontend_dir / "index.html").is_file():
        mount_dashboard(app, settings.frontend_dir)
    responses.install(app, settings)
    return app
