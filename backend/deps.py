"""FastAPI dependencies: the settings, a database session, and the bearer-token checks."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from .settings import Settings

_bearer = HTTPBearer(auto_error=False)


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as session:
        yield session


MAX_ID = 2**31 - 1  # ids and generation indices are 32-bit integers in every database

RunId = Annotated[int, Path(ge=1, le=MAX_ID, description="The run's id.")]
GenerationIndex = Annotated[int, Path(ge=0, le=MAX_ID, description="A generation index.")]
SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
SessionDep = Annotated[Session, Depends(get_session)]
Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


def _check(settings: Settings, credentials: HTTPAuthorizationCredentials | None) -> None:
    token = settings.api_token
    if not token:  # unset or empty (as compose passes an unset variable): no auth
        return
    if credentials is None or not secrets.compare_digest(credentials.credentials, token):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                            detail=[{"field": "Authorization", "message":
                                     "a valid 'Bearer <token>' header is required"}],
                            headers={"WWW-Authenticate": "Bearer"})


def require_write(settings: SettingsDep, credentials: Credentials) -> None:
    _check(settings, credentials)


def require_read(settings: SettingsDep, credentials: Credentials) -> None:
    if settings.read_token_required:
        _check(settings, credentials)


WriteAccess = Depends(require_write)
ReadAccess = Depends(require_read)
