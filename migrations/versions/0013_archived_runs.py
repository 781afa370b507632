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
    with op.batch_alter_table('runs') as batch:
        batch.add_column(sa.Column('archived', sa.Boolean(), nullable=False,
                                   server_default=sa.false()))
        batch.create_index(batch.f('ix_runs_archived'), ['archived'], unique=False)


def downgrade() -> None:
    with op.batch_alter_table('runs') as batch:
        batch.drop_index(batch.f('ix_runs_archived'))
        batch.drop_column('archived')
