"""The head's engine identity: recorded by the API at its start, read by every worker before
its first job (worker/tasks.py), so that a worker host installed from another version of the
project refuses to work rather than store results that differ."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from ..models import Deployment, utcnow

HEAD = "head"


def record_head(session: Session, identity: dict[str, Any]) -> None:
    """This head's identity, replacing the last one recorded (a head upgraded and restarted)."""
    row = session.get(Deployment, HEAD)
    if row is None:
        session.add(Deployment(name=HEAD, identity=identity))
    else:
        row.identity, row.updated_at = identity, utcnow()
    session.commit()


def head_identity(session: Session) -> dict[str, Any] | None:
    """The head's identity; None where no head has recorded one (one from before 0017)."""
    row = session.get(Deployment, HEAD)
    return None if row is None else dict(row.identity)
