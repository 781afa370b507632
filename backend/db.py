"""Engine and sessions. SQLite gets WAL and foreign keys (cascading deletes), so that the API
and local workers can share one file; Postgres needs nothing special."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

from . import changes
from .changes import Publish

SQLITE_BUSY_TIMEOUT_MS = 30_000


def make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(connection, _record) -> None:
            cursor = connection.cursor()
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA journal_mode=WAL")
            # In WAL mode NORMAL is still safe against a crash of any process (only a power
            # loss can drop the last commits) and saves an fsync per commit.
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
            cursor.close()

        return engine
    return create_engine(url, pool_pre_ping=True)


def session_factory(engine: Engine, publish: Publish | None = None) -> sessionmaker[Session]:
    """Sessions whose commits move the change sequence (backend/changes.py) and then call
    ``publish(seq)``: what tells the live streams of every API process that something moved."""
    factory = sessionmaker(bind=engine, expire_on_commit=False)
    changes.track(factory, publish)
    return factory


def sessions(factory: sessionmaker[Session]) -> Iterator[Session]:
    with factory() as session:
        yield session
