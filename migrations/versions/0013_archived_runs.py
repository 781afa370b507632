"""runs.archived: a run put out of the way without deleting it

The runs list hides archived runs unless asked for them (``archived=true``); their results,
links and comparisons stay. Every run stored before is not archived (the column's default).

Revision ID: 0013
Revises: 0012
Create Date: 2026-12-20 11:20:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0013'
down_revision: str | None = '0012'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Plain ALTERs, not a batch: on SQLite a batch may rebuild the table from its reflection,
    # which does not carry 0012's AUTOINCREMENT (run ids would be reused again). SQLite adds a
    # NOT NULL column with a constant default in place.
    op.add_column('runs', sa.Column('archived', sa.Boolean(), nullable=False,
                                    server_default=sa.false()))
    op.create_index(op.f('ix_runs_archived'), 'runs', ['archived'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_runs_archived'), table_name='runs')
    with op.batch_alter_table('runs', table_kwargs={'sqlite_autoincrement': True}) as batch:
        batch.drop_column('archived')
