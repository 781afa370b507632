"""replay videos

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-13 11:40:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0004'
down_revision: str | None = '0003'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('replays') as batch:
        batch.add_column(sa.Column('video', sa.LargeBinary(), nullable=True))
        batch.add_column(sa.Column('video_frames', sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('replays') as batch:
        batch.drop_column('video_frames')
        batch.drop_column('video')
