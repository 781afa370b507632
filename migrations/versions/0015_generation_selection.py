"""generations.selection: how each generation's elite was chosen

The elite's index in its population and every validation candidate's scores, as the engine
reported them, so that an elite's lineage shows each ancestor's validation score and whether
it was its generation's elite. Generations stored before have none (null): their lineage
infers the elite's index from the seeds (worker/evolution/lineage.py).

Revision ID: 0015
Revises: 0014
Create Date: 2026-12-21 14:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0015'
down_revision: str | None = '0014'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column('generations', sa.Column('selection', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('generations') as batch:
        batch.drop_column('selection')
