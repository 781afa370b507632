"""An ES run's dense vectors, by content digest (models.Checkpoint). Written once, never
changed: a put of a vector the run has already is nothing, so a retried gather is harmless."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ..models import Checkpoint


def put_checkpoint(session: Session, run_id: int, digest: str, data: bytes) -> None:
    if session.get(Checkpoint, (run_id, digest)) is not None:
        return
    session.add(Checkpoint(run_id=run_id, digest=digest, size=len(data), data=data))
    try:
        session.commit()
    except IntegrityError:  # another worker stored the same bytes a moment before
        session.rollback()


def checkpoint_bytes(session: Session, digest: str) -> bytes | None:
    """The bytes of ``digest`` from whichever run has them (they are the same bytes)."""
    return session.scalars(select(Checkpoint.data).where(Checkpoint.digest == digest)
                           .limit(1)).first()


def run_checkpoints(session: Session, run_id: int, digests: set[str]) -> dict[str, bytes]:
    """The run's vectors of these digests (what an elite document embeds)."""
    if not digests:
        return {}
    rows = session.execute(select(Checkpoint.digest, Checkpoint.data).where(
        Checkpoint.run_id == run_id, Checkpoint.digest.in_(digests)))
    return {digest: data for digest, data in rows}
