"""hyper.mutation_scale: stored configs say which sigma rule their HNE mutations used

HNE configs gained ``hyper.mutation_scale``, whose default for new runs is 'policy' (each
target's sigma measured in the policy's terms, worker/evolution/mutation_scale.py). Every
config stored before applied sigma as given ('absolute'): this writes that into each stored run
config and each replay's elite document (as 0005 did for hyper.form), so that the API and the
dashboard show, and a clone repeats, what the run really did. The engine reads a config lacking
the field the same way (worker.evolution.config.upgrade_stored).

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-18 23:40:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0011'
down_revision: str | None = '0010'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FIELD, LEGACY = "mutation_scale", "absolute"  # frozen here: what an absent field meant


def _upgraded(config):
    hyper = config.get("hyper", {}) if isinstance(config, dict) else None
    if not isinstance(hyper, dict) or FIELD in hyper:
        return None
    return {**config, "hyper": {**hyper, FIELD: LEGACY}}


def _downgraded(config):
    hyper = config.get("hyper") if isinstance(config, dict) else None
    if not isinstance(hyper, dict) or hyper.get(FIELD) != LEGACY:
        return None  # a run of the new rule: older code refuses it with a clear error
    return {**config, "hyper": {k: v for k, v in hyper.items() if k != FIELD}}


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


def upgrade() -> None:
    _rewrite(_upgraded)


def downgrade() -> None:
    _rewrite(_downgraded)
