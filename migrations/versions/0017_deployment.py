"""deployment: the head's engine identity, which worker hosts compare with their own

A worker installed from another version of the project plays the same genomes to other
numbers. ``hne serve`` records its engine identity here at every start
(worker/evolution/identity.py); a worker whose identity differs refuses to work. No row (a
head from before this revision) means no check: the old behaviour.

Revision ID: 0017
Revises: 0016
Create Date: 2026-12-23 16:10:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0017'
down_revision: str | None = '0016'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'deployment',
        sa.Column('name', sa.String(length=32), nullable=False),
        sa.Column('identity', sa.JSON(), nullable=False),
        sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint('name'),
    )


def downgrade() -> None:
    op.drop_table('deployment')
