"""checkpoints (an ES run's dense vectors) and generations.algorithm_stats

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-14 17:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0009'
down_revision: str | None = '0008'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'checkpoints',
        sa.Column('run_id', sa.Integer(), nullable=False),
        sa.Column('digest', sa.String(length=71), nullable=False),
        sa.Column('size', sa.Integer(), nullable=False),
        sa.Column('data', sa.LargeBinary(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['run_id'], ['runs.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('run_id', 'digest'),
    )
    op.create_index('ix_checkpoints_digest', 'checkpoints', ['digest'])
    # Nullable: generations stored before this version have no algorithm statistics.
    with op.batch_alter_table('generations') as batch:
        batch.add_column(sa.Column('algorithm_stats', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('generations') as batch:
        batch.drop_column('algorithm_stats')
    op.drop_index('ix_checkpoints_digest', table_name='checkpoints')
    op.drop_table('checkpoints')
