"""runs.state_generation, runs.state_phase: where a run's state stands, beside the state

Every chunk job asks where its run stands (``crud.run_phase``), and every chunk store checks it
again as its fence (``crud.store_chunk``). Both read the generation and phase out of the state's
JSON, which holds the whole population's seed lists: at N = 10,000 genomes Postgres took 8 ms
to detoast and parse it for each read, and the database was the busiest process of a dispatch
bench (bench/bench_dispatch.py). The two values now live in columns of their own, written with
every state (backend/models.py: ``Run`` sets them whenever ``state`` is assigned). Runs stored
before are filled in from their states here; a run with no state has neither.

Revision ID: 0018
Revises: 0017
Create Date: 2026-12-23 20:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0018'
down_revision: str | None = '0017'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column('runs', sa.Column('state_generation', sa.Integer(), nullable=True))
    op.add_column('runs', sa.Column('state_phase', sa.String(length=16), nullable=True))
    runs = sa.table('runs', sa.column('state', sa.JSON), sa.column('state_generation'),
                    sa.column('state_phase'))
    op.get_bind().execute(runs.update().where(runs.c.state.is_not(None)).values(
        state_generation=runs.c.state['generation'].as_integer(),
        state_phase=runs.c.state['phase'].as_string()))


def downgrade() -> None:
    with op.batch_alter_table('runs', table_kwargs={'sqlite_autoincrement': True}) as batch:
        batch.drop_column('state_phase')
        batch.drop_column('state_generation')
