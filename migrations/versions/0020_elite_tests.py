"""elite_tests, replays.render: a test of any generation's elite, played as a replay

A comparison scored its runs by the final test only when every run's scored generation was its
last, and by the elite's validation mean otherwise: a number chosen on those very episodes and
so biased upwards. Now a run is scored at the budget by a test of the elite of its scored
generation on fresh seeds (worker/evolution/episode_seeds.py), one row per (run, generation,
episodes), played as a replay that renders no video. Replays written before rendered one
(``render`` true).

Revision ID: 0020
Revises: 0019
Create Date: 2026-12-25 04:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0020'
down_revision: str | None = '0019'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column('replays', sa.Column('render', sa.Boolean(), server_default=sa.true(),
                                       nullable=False))
    op.create_table(
        'elite_tests',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('run_id', sa.Integer(), nullable=False),
        sa.Column('generation', sa.Integer(), nullable=False),
        sa.Column('episodes', sa.Integer(), nullable=False),
        sa.Column('replay_id', sa.Integer(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['run_id'], ['runs.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['replay_id'], ['replays.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('run_id', 'generation', 'episodes',
                            name='uq_elite_tests_run_generation_episodes'),
    )
    op.create_index(op.f('ix_elite_tests_run_id'), 'elite_tests', ['run_id'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_elite_tests_run_id'), table_name='elite_tests')
    op.drop_table('elite_tests')
    with op.batch_alter_table('replays') as batch:
        batch.drop_column('render')
