"""The API's documented answers: every 4xx an operation can give, and security only where
it is required.

FastAPI documents a 422 in its own error shape and a bearer scheme wherever the dependency is
used; the API answers every 4xx as ``ErrorPublic`` (backend/main.py), and reads need no token
unless ``HNE_READ_TOKEN_REQUIRED``. This rewrites the generated document to say exactly that, so
that a client generated from it (and schemathesis' conformance checks) meet what is sent.
"""

from __future__ import annotations

import re
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from ..schemas import ErrorPublic
from ..settings import Settings

ERROR_REF = {"$ref": "#/components/schemas/ErrorPublic"}
DESCRIPTIONS = {
    400: "The body could not be parsed (not JSON, or not the declared content type).",
    401: "A valid 'Authorization: Bearer <token>' header is required.",
    404: "The run, replay, generation or elite named in the path does not exist.",
    409: "Not possible in the run's current state (or its stored config no longer validates).",
    413: "The request body is larger than this server accepts.",
    422: "A field is invalid: each entry names the field and the reason.",
    503: "This server process has as many live streams open as it allows; try again after "
         "the Retry-After header's seconds.",
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """What a route declares beyond what the document shows by itself (path parameters give
    404, bodies 400/413/422, writes 401): ``responses=errors(409)``."""
    return {code: {"model": ErrorPublic, "description": DESCRIPTIONS[code]} for code in codes}


def _error(code: int) -> dict[str, Any]:
    return {"description": DESCRIPTIONS[code],
            "content": {"application/json": {"schema": ERROR_REF}}}


def document(app: FastAPI, settings: Settings) -> dict[str, Any]:
    """The OpenAPI document with the API's real error answers and security."""
    schema = get_openapi(title=app.title, version=app.version, description=app.description,
                         routes=app.routes)
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    error = ErrorPublic.model_json_schema(ref_template="#/components/schemas/{model}")
    components.update(error.pop("$defs", {}))
    components["ErrorPublic"] = error
    for name in ("HTTPValidationError", "ValidationError"):  # FastAPI's shape: never sent
        components.pop(name, None)
    reads_need_token = bool(settings.api_token and settings.read_token_required)
    for operation in (op for ops in schema["paths"].values() for op in ops.values()):
        responses = operation.setdefault("responses", {})
        codes = {int(c) for c in responses if c.isdigit() and int(c) >= 400}
        where = {p["in"] for p in operation.get("parameters", [])}
        if where or "requestBody" in operation:
            codes.add(422)
        if "requestBody" in operation:
            codes |= {400, 413}
        if "path" in where:
            codes.add(404)
        # Writes declare HTTPBearer (backend/deps.py); reads only read the header when told.
        writes = bool(operation.get("security"))
        if settings.api_token and (writes or reads_need_token):
            codes.add(401)
            operation["security"] = [{"HTTPBearer": []}]
        else:
            operation.pop("security", None)
        for code in sorted(codes):
            responses[str(code)] = _error(code)
    if not settings.api_token:
        schema["components"].pop("securitySchemes", None)
    elif reads_need_token or any(op.get("security") for ops in schema["paths"].values()
                                 for op in ops.values()):
        schema["components"].setdefault("securitySchemes", {})["HTTPBearer"] = {
            "type": "http", "scheme": "bearer"}
    return schema


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """The methods the document lists for the path template that ``path`` fills in."""
    for template, operations in app.openapi()["paths"].items():
        pattern = "^" + re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template)) + "$"
        if re.match(pattern, path):
            methods = sorted(m.upper() for m in operations)
            return [*methods, "HEAD"] if "GET" in methods else methods
    return []


def install(app: FastAPI, settings: Settings) -> None:
    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = document(app, settings)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
