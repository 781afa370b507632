"""The change feed: runs.change_seq, the change counter and run deletions' tombstones

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-14 10:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0007'
down_revision: str | None = '0006'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Runs stored before this version start at 0: a stream that connects without a
    # Last-Event-ID reads them as they are, and every later change moves them past it.
    with op.batch_alter_table('runs') as batch:
        batch.add_column(sa.Column('change_seq', sa.BigInteger(), nullable=False,
                                   server_default='0'))
        batch.create_index(batch.f('ix_runs_change_seq'), ['change_seq'], unique=False)
    op.create_table('change_counter',
                    sa.Column('id', sa.Integer(), nullable=False),
                    sa.Column('seq', sa.BigInteger(), nullable=False),
                    sa.PrimaryKeyConstraint('id'))
    op.create_table('run_deletions',
                    sa.Column('seq', sa.BigInteger(), autoincrement=False, nullable=False),
                    sa.Column('run_id', sa.Integer(), nullable=False),
                    sa.PrimaryKeyConstraint('seq'))


def downgrade() -> None:
    op.drop_table('run_deletions')
    op.drop_table('change_counter')
    with op.batch_alter_table('runs') as batch:
        batch.drop_index(batch.f('ix_runs_change_seq'))
        batch.drop_column('change_seq')
