"""runs.initial_policies: generation 0's probe (chunk correlation, pre-activations, actions)

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-14 03:50:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0006'
down_revision: str | None = '0005'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Nullable: runs started before this version were never probed, and stay as they are.
    with op.batch_alter_table('runs') as batch:
        batch.add_column(sa.Column('initial_policies', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('runs') as batch:
        batch.drop_column('initial_policies')
