"""runs.repeat_of: the run a clone repeats (the same config and seed)

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-14 13:20:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0008'
down_revision: str | None = '0007'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    # Nullable: a run made before this version is not known as a repeat (compare still finds
    # repeats by their configs, crud.without_repeats).
    with op.batch_alter_table('runs') as batch:
        batch.add_column(sa.Column('repeat_of', sa.Integer(), nullable=True))
        batch.create_foreign_key('fk_runs_repeat_of', 'runs', ['repeat_of'], ['id'],
                                 ondelete='SET NULL')


def downgrade() -> None:
    with op.batch_alter_table('runs') as batch:
        batch.drop_constraint('fk_runs_repeat_of', type_='foreignkey')
        batch.drop_column('repeat_of')
