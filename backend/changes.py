"""The change sequence: one number that every commit changing a run moves, in commit order.

Live streams (backend/feed.py) follow this number instead of polling every run for every
client: a run's ``change_seq`` is the value of its last change, so "what changed since s" is
one indexed query, and a client that reconnects with ``Last-Event-ID: s`` gets exactly the
runs that moved while it was away (deleted ones from their tombstones, ``run_deletions``).

It is kept by session events that ``track`` installs on every session factory
(backend/db.py), so no store function can forget it:

- ``after_flush`` notes the runs a flush touched: a run added, changed or deleted, or a
  generation, chunk result or replay of a run added or changed;
- ``before_commit`` takes the counter's next value (one upsert on a one-row table), writes it
  into those runs' ``change_seq`` and a tombstone per deleted run, and on Postgres queues a
  ``NOTIFY``, which the database delivers when (and only if) the transaction commits;
- ``after_commit`` hands the value to the process's ``publish`` hook (Redis pub/sub, this
  process's own feed).

Order. On Postgres the counter's row lock is held to the commit, so the next writer reads
the value only after this one committed: values are taken in commit order, and a reader
that has seen s has seen every change numbered up to s. SQLite has one writer at a time,
which gives the same. Every transaction locks its runs' rows before the counter, never the
other way round, so two writers cannot wait on each other in a cycle.

The idea of a transactional change number that readers resume from is CouchDB's ``_changes``
feed and Postgres logical replication's LSN; we need only its simplest form.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from sqlalchemy import event, func, select, text, update
from sqlalchemy.dialects.postgresql import insert as postgres_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session, defer, sessionmaker
from sqlalchemy.orm.attributes import set_committed_value

from .models import ChangeCounter, ChunkResult, Generation, Replay, Run, RunDeletion

REDIS_CHANNEL = "hne:changes"  # Redis pub/sub: the message is the new sequence value
POSTGRES_CHANNEL = "hne_changes"  # LISTEN/NOTIFY: the payload is the new sequence value
COUNTER_ID = 1
_TOUCHED = "hne_changes_touched"  # session.info keys: what this transaction changed
_DELETED = "hne_changes_deleted"
_SEQ = "hne_changes_seq"

Publish = Callable[[int], None]
log = logging.getLogger(__name__)


def track(factory: sessionmaker[Session], publish: Publish | None = None) -> None:
    """Make every commit of ``factory``'s sessions that changes a run move the sequence, and
    call ``publish(seq)`` after it committed (it must not raise: the data is stored)."""
    event.listen(factory, "after_flush", _collect)
    event.listen(factory, "before_commit", _bump)
    event.listen(factory, "after_rollback", _forget)

    def after_commit(session: Session) -> None:
        seq = session.info.pop(_SEQ, None)
        if seq is not None and publish is not None:
            publish(seq)

    event.listen(factory, "after_commit", after_commit)


def _collect(session: Session, _flush_context) -> None:
    """After a flush, ``new``/``dirty``/``deleted`` still hold what it wrote."""
    touched = session.info.setdefault(_TOUCHED, set())
    deleted = session.info.setdefault(_DELETED, set())
    for obj in (*session.new, *session.dirty):
        if isinstance(obj, Run):
            touched.add(obj.id)
        elif isinstance(obj, Generation | ChunkResult | Replay) and obj.run_id is not None:
            touched.add(obj.run_id)
    for obj in session.deleted:
        if isinstance(obj, Run):
            deleted.add(obj.id)


def _forget(session: Session) -> None:
    for key in (_TOUCHED, _DELETED, _SEQ):
        session.info.pop(key, None)


def _bump(session: Session) -> None:
    session.flush()
    deleted = session.info.pop(_DELETED, set())
    touched = session.info.pop(_TOUCHED, set()) - deleted
    if not touched and not deleted:
        return
    connection = session.connection()
    ids = sorted(touched)
    if ids:  # the runs' rows first, the counter last: one lock order for every writer.
        # FOR NO KEY UPDATE, not FOR UPDATE: it leaves the KEY SHARE locks that inserting a
        # chunk or generation takes on its run alone (two such writers would deadlock).
        connection.execute(select(Run.id).where(Run.id.in_(ids)).order_by(Run.id)
                           .with_for_update(key_share=True))
    seq = next_seq(session)
    if ids:
        # updated_at set to itself: a change number is not progress (backend/stalls.py)
        connection.execute(update(Run).where(Run.id.in_(ids))
                           .values(change_seq=seq, updated_at=Run.updated_at))
        for obj in list(session.identity_map.values()):
            if isinstance(obj, Run) and obj.id in touched:
                set_committed_value(obj, "change_seq", seq)
    if deleted:
        connection.execute(RunDeletion.__table__.insert(),
                           [{"seq": seq, "run_id": run_id} for run_id in sorted(deleted)])
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_notify(:channel, :seq)"),
                           {"channel": POSTGRES_CHANNEL, "seq": str(seq)})
    session.info[_SEQ] = seq


def next_seq(session: Session) -> int:
    """The counter's next value (the row is made on first use: a new or emptied database)."""
    dialect = session.connection().dialect.name
    insert = postgres_insert if dialect == "postgresql" else sqlite_insert
    statement = insert(ChangeCounter).values(id=COUNTER_ID, seq=1).on_conflict_do_update(
        index_elements=[ChangeCounter.id], set_={"seq": ChangeCounter.seq + 1},
    ).returning(ChangeCounter.seq)
    return int(session.connection().execute(statement).scalar_one())


def current_seq(session: Session) -> int:
    """The last value taken (0 before any change)."""
    return int(session.scalar(select(ChangeCounter.seq).where(
        ChangeCounter.id == COUNTER_ID)) or 0)


@dataclass(frozen=True)
class Changes:
    """What moved after a sequence value, up to ``seq``: runs with their latest state (each
    once, however often it changed) and tombstones, both in sequence order."""

    seq: int
    runs: Sequence[Run]
    deleted: Sequence[tuple[int, int]]  # (seq, run id)


def changes_since(session: Session, after: int) -> Changes:
    """Everything after ``after``. The runs are read without their algorithm state (the
    largest column, which no stream sends)."""
    seq = current_seq(session)
    if seq <= after:
        return Changes(seq, [], [])
    runs = session.scalars(select(Run).options(defer(Run.state)).where(
        Run.change_seq > after, Run.change_seq <= seq).order_by(Run.change_seq, Run.id)).all()
    deleted = session.execute(select(RunDeletion.seq, RunDeletion.run_id).where(
        RunDeletion.seq > after, RunDeletion.seq <= seq).order_by(RunDeletion.seq)).all()
    return Changes(seq, runs, [(int(s), int(r)) for s, r in deleted])


def run_count(session: Session) -> int:
    return int(session.scalar(select(func.count()).select_from(Run)) or 0)


def redis_publisher(redis_url: str) -> Publish:
    """Publish each new value on Redis (best effort: a lost message costs the streams a poll
    interval of latency, never an event, since they read the database)."""
    from redis import Redis
    from redis.exceptions import RedisError

    client = Redis.from_url(redis_url, socket_timeout=1.0, socket_connect_timeout=1.0)

    def publish(seq: int) -> None:
        try:
            client.publish(REDIS_CHANNEL, str(seq))
        except RedisError as exc:
            log.debug("change %d not published: %s", seq, exc)

    return publish


def fan_out(*hooks: Publish | None) -> Publish | None:
    """One hook calling each of ``hooks`` (None where none is given)."""
    present = [hook for hook in hooks if hook is not None]
    if not present:
        return None

    def publish(seq: int) -> None:
        for hook in present:
            hook(seq)

    return publish
