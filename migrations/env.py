"""Alembic environment: the URL comes from the config (set by backend.migrate) or settings."""

from __future__ import annotations

from alembic import context

from backend.db import make_engine
from backend.models import Base
from backend.settings import get_settings

config = context.config
target_metadata = Base.metadata


def _url() -> str:
    return config.get_main_option("sqlalchemy.url") or get_settings().resolved_database_url


def run_migrations_offline() -> None:
    context.configure(url=_url(), target_metadata=target_metadata, literal_binds=True,
                      render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    """On SQLite, foreign keys are off while migrating: a batch operation rebuilds a table
    (create a copy, drop the old, rename), and dropping ``runs`` with them on would cascade
    into every run's generations, elites and results (it did, for 0008, before this).
    The pragma only acts outside a transaction; the migrated schema is checked against its
    foreign keys before the commit, as SQLite's "other kinds of table schema changes" asks.
    https://www.sqlite.org/lang_altertable.html, https://alembic.sqlalchemy.org/en/latest/batch.html"""
    engine = make_engine(_url())
    with engine.connect() as connection:
        sqlite = connection.dialect.name == "sqlite"
        if sqlite:
            connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
            connection.commit()  # ends the transaction the statement began, so that
            # alembic's own transaction below is the one that commits the migration
        context.configure(connection=connection, target_metadata=target_metadata,
                          render_as_batch=sqlite)
        with context.begin_transaction():
            context.run_migrations()
            if sqlite:
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                if broken:
                    raise RuntimeError(f"migrating left rows whose foreign keys point nowhere: "
                                       f"{broken[:5]}")
        if sqlite:
            connection.exec_driver_sql("PRAGMA foreign_keys=ON")
            connection.commit()
    engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
