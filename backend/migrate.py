"""Schema migrations with Alembic, run by the app on start and by ``hne db upgrade``.

Several processes may start on one new database at once (two ``hne serve``, or an API and
``hne db upgrade`` on another machine). Alembic does not guard against that: on SQLite its DDL
is not transactional, and both processes would create the same tables, so one of them died of
"table runs already exists". ``upgrade`` therefore holds a lock across the whole upgrade, an
advisory lock on Postgres and an exclusive ``flock`` on a file beside a SQLite database; the
second process then finds the schema at head and has nothing to do.
"""

from __future__ import annotations

import contextlib
import fcntl
import zlib
from collections.abc import Iterator
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import text

from .db import make_engine

MIGRATIONS = Path(__file__).resolve().parents[1] / "migrations"
# Postgres advisory locks are named by a 64-bit key: a fixed one, derived from a name.
ADVISORY_LOCK_KEY = zlib.crc32(b"hne-lab:migrations")
SQLITE_LOCK_SUFFIX = ".migrate.lock"


def alembic_config(url: str) -> Config:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return config


def upgrade(url: str, revision: str = "head") -> None:
    with migration_lock(url):
        command.upgrade(alembic_config(url), revision)


@contextlib.contextmanager
def migration_lock(url: str) -> Iterator[None]:
    """Held by one process at a time per database, for as long as the block runs."""
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if not path or path == ":memory:":  # private to this process: nothing to race
            yield
            return
        lock = Path(path + SQLITE_LOCK_SUFFIX)
        lock.parent.mkdir(parents=True, exist_ok=True)
        with lock.open("a") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)
        return
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            if connection.dialect.name != "postgresql":  # no other server is supported
                yield
                return
            connection.execute(text("SELECT pg_advisory_lock(:key)"), {"key": ADVISORY_LOCK_KEY})
            connection.commit()
            try:
                yield
            finally:
                connection.execute(text("SELECT pg_advisory_unlock(:key)"),
                                   {"key": ADVISORY_LOCK_KEY})
                connection.commit()
    finally:
        engine.dispose()
