"""FastAPI dependencies: the settings, a database session, and the bearer-token checks."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from .schemas import MAX_ID
from .settings import Settings

_bearer = HTTPBearer(auto_error=False)


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as session:
        yield session



RunId = Annotated[int, Path(ge=1, le=MAX_ID, description="The run's id.")]
SweepId = Annotated[int, Path(ge=1, le=MAX_ID, description="The sweep's id.")]
GenerationIndex = Annotated[int, Path(ge=0, le=MAX_ID, description="A generation index.")]
SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
SessionDep = Annotated[Session, Depends(get_session)]
Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


def _check(settings: Settings, presented: str | None) -> None:
    token = settings.api_token
    if not token:  # unset or empty (as compose passes an unset variable): no auth
        return
    if presented is None or not secrets.compare_digest(presented, token):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                            detail=[{"field": "Authorization", "message":
                                     "a valid 'Bearer <token>' header is required",
                                     "type": "unauthorized"}],
                            headers={"WWW-Authenticate": "Bearer"})


def require_write(settings: SettingsDep, credentials: Credentials) -> None:
    _check(settings, credentials.credentials if credentials else None)


def require_read(settings: SettingsDep, request: Request) -> None:
    """Reads need the token only with ``HNE_READ_TOKEN_REQUIRED``. The header is read here
    rather than through ``HTTPBearer``, so that the OpenAPI document declares bearer
    security only on the writes (backend/api/responses.py adds it to reads when required)."""
    if settings.read_token_required:
        scheme, _, presented = request.headers.get("authorization", "").partition(" ")
        _check(settings, presented if scheme.lower() == "bearer" and presented else None)


WriteAccess = Depends(require_write)
ReadAccess = Depends(require_read)
