"""hyper form and sizing: stored configs say what they meant

HNE configs gained ``hyper.form`` and ``hyper.sizing``, whose defaults for new runs are
'linear' and 'auto'. Every config stored before meant the relu form at explicit sizes: this
writes that into each stored run config and each replay's elite document, so that anything
reading the database (the engine, the API, the dashboard) sees what the run really used. The
engine reads a config lacking them the same way (worker.evolution.config.upgrade_stored).

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-14 01:40:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0005'
down_revision: str | None = '0004'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

LEGACY = {"form": "relu", "sizing": "explicit"}  # frozen here: what an absent field meant


def _upgraded(config):
    if not isinstance(config, dict):
        return None
    hyper = config.get("hyper", {})
    if not isinstance(hyper, dict) or all(k in hyper for k in LEGACY):
        return None
    return {**config, "hyper": {**LEGACY, **hyper}}


def _rewrite(change) -> None:
    """Apply ``change`` (config -> new config, or None to keep it) to every stored config: the
    runs' and the one in each replay's elite document."""
    bind = op.get_bind()
    runs = sa.table("runs", sa.column("id", sa.Integer), sa.column("config", sa.JSON))
    for row_id, config in bind.execute(sa.select(runs.c.id, runs.c.config)).all():
        new = change(config)
        if new is not None:
            bind.execute(runs.update().where(runs.c.id == row_id).values(config=new))
    replays = sa.table("replays", sa.column("id", sa.Integer), sa.column("document", sa.JSON))
    for row_id, document in bind.execute(sa.select(replays.c.id, replays.c.document)).all():
        new = change(document.get("config")) if isinstance(document, dict) else None
        if new is not None:
            bind.execute(replays.update().where(replays.c.id == row_id)
                         .values(document={**document, "config": new}))


def _downgraded(config):
    hyper = config.get("hyper") if isinstance(config, dict) else None
    if not isinstance(hyper, dict) or any(hyper.get(k) != v for k, v in LEGACY.items()):
        return None  # a run of a new form: older code refuses it with a clear error
    return {**config, "hyper": {k: v for k, v in hyper.items() if k not in LEGACY}}


def upgrade() -> None:
    _rewrite(_upgraded)


def downgrade() -> None:
    _rewrite(_downgraded)
