"""runs.test_returns and runs.frames_test: every return of the final test, not only its mean

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-14 20:10:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0010'
down_revision: str | None = '0009'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Nullable: runs tested before this version kept only the mean (test_score).
    with op.batch_alter_table('runs') as batch:
        batch.add_column(sa.Column('test_returns', sa.JSON(), nullable=True))
        batch.add_column(sa.Column('frames_test', sa.BigInteger(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('runs') as batch:
        batch.drop_column('frames_test')
        batch.drop_column('test_returns')
