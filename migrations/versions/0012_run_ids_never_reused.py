"""Run ids are never handed out twice: SQLite's runs table gets AUTOINCREMENT

A run's id is its name in every link, compare URL and note. SQLite's plain integer key hands
the largest id out again once that row is deleted, so deleting the newest run and creating
another gave the new run the deleted one's id (and the change feed's tombstone for the
deleted run then named the new run). With AUTOINCREMENT SQLite keeps the largest id it ever
gave in sqlite_sequence and never goes back (https://www.sqlite.org/autoinc.html); this
rebuilds the table with it (batch mode: copy, drop, rename; migrations/env.py turns foreign
keys off around it) and starts the sequence past every id a stored run or a deletion's
tombstone holds. Ids a database reused before this version stay as they are: no stored run's
id changes. Postgres needs nothing: its serial sequence never hands out a number twice.

Revision ID: 0012
Revises: 0011
Create Date: 2026-12-20 10:50:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0012'
down_revision: str | None = '0011'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    bind = op.get_bind()
    if bind.dialect.name != 'sqlite':
        return
    with op.batch_alter_table('runs', recreate='always',
                              table_kwargs={'sqlite_autoincrement': True}):
        pass
    highest = bind.execute(sa.text(
        "SELECT max(m) FROM (SELECT max(id) AS m FROM runs "
        "UNION ALL SELECT max(run_id) AS m FROM run_deletions)")).scalar() or 0
    bind.execute(sa.text("DELETE FROM sqlite_sequence WHERE name = 'runs'"))
    bind.execute(sa.text("INSERT INTO sqlite_sequence (name, seq) VALUES ('runs', :seq)"),
                 {"seq": highest})


def downgrade() -> None:
    bind = op.get_bind()
    if bind.dialect.name != 'sqlite':
        return
    with op.batch_alter_table('runs', recreate='always',
                              table_kwargs={'sqlite_autoincrement': False}):
        pass
