"""sweeps, and runs.sweep_id / runs.sweep_point: runs made as one object

A sweep is a base config, the fields it sweeps and the points they expand to; each of its runs
names it and its point. Every run stored before belongs to no sweep (null), as a run made by
hand does.

Revision ID: 0014
Revises: 0013
Create Date: 2026-12-21 13:30:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0014'
down_revision: str | None = '0013'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'sweeps',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('name', sa.String(length=200), nullable=False),
        sa.Column('spec', sa.JSON(), nullable=False),
        sa.Column('points', sa.JSON(), nullable=False),
        sa.Column('seeds', sa.Integer(), nullable=False),
        sa.Column('parallel', sa.Integer(), nullable=False),
        sa.Column('estimate', sa.JSON(), nullable=False),
        sa.Column('paused', sa.Boolean(), nullable=False, server_default=sa.false()),
        sa.Column('cancelled_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('admitted_at', sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint('id'),
    )
    # A batch, for the foreign key SQLite cannot ALTER in: it rebuilds the table, so it must
    # carry 0012's AUTOINCREMENT (run ids never reused) explicitly, and the sequence's value
    # (the largest id ever given, a deleted run's perhaps), which the copy would lose.
    highest = _sqlite_sequence()
    with op.batch_alter_table('runs', table_kwargs={'sqlite_autoincrement': True}) as batch:
        batch.add_column(sa.Column('sweep_id', sa.Integer(), nullable=True))
        batch.add_column(sa.Column('sweep_point', sa.Integer(), nullable=True))
        batch.create_index(batch.f('ix_runs_sweep_id'), ['sweep_id'], unique=False)
        batch.create_foreign_key('fk_runs_sweep_id', 'sweeps', ['sweep_id'], ['id'],
                                 ondelete='SET NULL')
    _restore_sqlite_sequence(highest)


def _sqlite_sequence() -> int | None:
    bind = op.get_bind()
    if bind.dialect.name != 'sqlite':
        return None
    return bind.execute(sa.text(
        "SELECT seq FROM sqlite_sequence WHERE name = 'runs'")).scalar() or 0


def _restore_sqlite_sequence(highest: int | None) -> None:
    if highest is None:
        return
    bind = op.get_bind()
    now = bind.execute(sa.text("SELECT max(id) FROM runs")).scalar() or 0
    bind.execute(sa.text("DELETE FROM sqlite_sequence WHERE name = 'runs'"))
    bind.execute(sa.text("INSERT INTO sqlite_sequence (name, seq) VALUES ('runs', :seq)"),
                 {"seq": max(highest, now)})


def downgrade() -> None:
    highest = _sqlite_sequence()
    with op.batch_alter_table('runs', table_kwargs={'sqlite_autoincrement': True}) as batch:
        batch.drop_constraint('fk_runs_sweep_id', type_='foreignkey')
        batch.drop_index(batch.f('ix_runs_sweep_id'))
        batch.drop_column('sweep_point')
        batch.drop_column('sweep_id')
    _restore_sqlite_sequence(highest)
    op.drop_table('sweeps')
