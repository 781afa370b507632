"""One listener per API process for the change sequence, fanned out to every open stream.

Before, every Server-Sent-Events client polled the database by itself twice a second, and a
run-list client reloaded every run each time: the cost grew as clients × runs. Now one
``ChangeFeed`` per process follows the change sequence (backend/changes.py) and reads *what
moved* once, into a ``Batch`` whose run-list events are rendered once for all clients; a
per-run client wakes only when its own run moved, and then reads only that run's new rows.

How it learns of a change, fastest first; any one is enough, and the last one alone is
correct (the database is the source of truth, a notification only a hint to look now):

- this process's own commits poke it directly (the session factory's publish hook);
- Redis pub/sub on ``REDIS_CHANNEL`` where Redis is configured (workers publish there);
- Postgres ``LISTEN`` where that is the database (every commit that moves the sequence
  queues a ``NOTIFY``, delivered by Postgres at commit, whoever wrote it);
- and whatever happens to those, it reads the counter every ``POLL_S``: a lost
  notification, a Redis that was flushed or restarted, costs at most that much latency.

Idle streams cost nothing but a waiting coroutine; a client that disconnects is dropped at
once (Starlette cancels its stream); at most ``Settings.max_streams`` are open per process.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

from sqlalchemy import make_url
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from . import changes
from .exceptions import StreamLimitError
from .schemas import RunPublic
from .settings import Settings

POLL_S = 1.0  # the counter is read this often whatever the notifications say
# ...and at most this often however many commits poke it: every stored chunk is a change, and
# at a few hundred a second one read for each was a busy API's largest cost (bench_dispatch).
# Commits in between are read together; a stream learns of them at most this much later.
READ_GAP_S = 0.05
RECONNECT_S = 1.0  # a listener whose connection broke tries again after this long
BATCHES_KEPT = 512  # how far back a slow or reconnecting client is served from memory
STREAM_RETRY_AFTER_S = 5

log = logging.getLogger(__name__)


def sse(event: str, data: object, event_id: int | None = None) -> str:
    """One Server-Sent Event; ``event_id`` is what the browser sends back as Last-Event-ID."""
    head = f"id: {event_id}\n" if event_id is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(data, default=str)}\n\n"


def list_events(found: changes.Changes) -> list[str]:
    """The run list's events for these changes, in sequence order: each run's latest row
    (without its config) and each deletion, with its sequence value as the event id."""
    rows = [(run.change_seq, sse("run", RunPublic.model_validate(run).model_dump(
        mode="json", exclude={"config"}), run.change_seq)) for run in found.runs]
    gone = [(seq, sse("deleted", {"id": run_id}, seq)) for seq, run_id in found.deleted]
    return [event for _, event in sorted(rows + gone, key=lambda item: item[0])]


@dataclass(frozen=True)
class Batch:
    """What moved between two sequence values: the runs (id → status, None when deleted)
    and the run list's rendered events."""

    after: int
    seq: int
    moved: dict[int, str | None]
    events: list[str]


def read_batch(session: Session, after: int) -> Batch:
    found = changes.changes_since(session, after)
    moved: dict[int, str | None] = {run.id: run.status for run in found.runs}
    for _, run_id in found.deleted:
        moved.setdefault(run_id, None)
    return Batch(after, found.seq, moved, list_events(found))


@dataclass
class Slot:
    """One open stream's place under the cap; released once, whichever way the stream ends."""

    feed: ChangeFeed
    released: bool = False

    def release(self) -> None:
        if not self.released:
            self.released = True
            self.feed.streams -= 1


@dataclass
class ChangeFeed:
    settings: Settings
    sessions: sessionmaker[Session] | None = None
    seq: int = 0
    streams: int = 0
    batches: deque[Batch] = field(default_factory=lambda: deque(maxlen=BATCHES_KEPT))
    listening: set[str] = field(default_factory=set)
    _loop: asyncio.AbstractEventLoop | None = None
    _wake: asyncio.Event | None = None
    _moved: asyncio.Condition | None = None
    _tasks: list[asyncio.Task] = field(default_factory=list)

    @property
    def sources(self) -> list[str]:
        """Where this feed can hear of changes, besides its own process and the poll."""
        found = []
        if changes_on_postgres(self.settings):
            found.append("postgres")
        if self.settings.redis_url:
            found.append("redis")
        return found

    async def start(self) -> None:
        if self._loop is not None:
            return
        self._loop = asyncio.get_running_loop()
        self._wake, self._moved = asyncio.Event(), asyncio.Condition()
        try:
            self.seq = await run_in_threadpool(self._current)
        except SQLAlchemyError as exc:  # the poll catches up once the database answers
            log.warning("change feed: database not readable at start: %s", exc)
        self._tasks = [asyncio.create_task(self._follow(), name="change-feed")]
        listeners = {"postgres": self._listen_postgres, "redis": self._listen_redis}
        self._tasks += [asyncio.create_task(listeners[s](), name=f"change-feed-{s}")
                        for s in self.sources]

    async def stop(self) -> None:
        pending = set(self._tasks)
        while pending:  # again until they end: a library may swallow one cancellation
            for task in pending:
                task.cancel()
            _, pending = await asyncio.wait(pending, timeout=1.0)
        self._tasks, self._loop = [], None

    def poke(self, _seq: int | None = None) -> None:
        """Look now (thread-safe): this process's sessions call it after each change."""
        loop, wake = self._loop, self._wake
        if loop is not None and wake is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop is shutting down
                loop.call_soon_threadsafe(wake.set)

    async def admit(self) -> Slot:
        """A place for one more stream, or 503 when this process has ``max_streams`` open."""
        await self.start()
        if self.streams >= self.settings.max_streams:
            raise StreamLimitError(
                f"this server process has {self.streams} live streams open, its limit "
                "(HNE_MAX_STREAMS); try again shortly, or poll the REST API",
                retry_after_s=STREAM_RETRY_AFTER_S)
        self.streams += 1
        return Slot(self)

    async def wait(self, cursor: int, timeout: float) -> Sequence[Batch] | None:
        """The batches after ``cursor``, as soon as there are any ([] after ``timeout``);
        None when ``cursor`` is older than what is kept (the caller reads the database)."""
        await self.start()
        assert self._moved is not None
        if self.seq <= cursor:
            try:
                async with asyncio.timeout(timeout), self._moved:
                    await self._moved.wait_for(lambda: self.seq > cursor)
            except TimeoutError:
                return []
        return self.since(cursor)

    def since(self, cursor: int) -> Sequence[Batch] | None:
        if cursor >= self.seq:
            return []
        if not self.batches or self.batches[0].after > cursor:
            return None
        return [batch for batch in self.batches if batch.seq > cursor]

    def _current(self) -> int:
        assert self.sessions is not None
        with self.sessions() as session:
            return changes.current_seq(session)

    def _read(self, after: int) -> Batch:
        assert self.sessions is not None
        with self.sessions() as session:
            return read_batch(session, after)

    async def _follow(self) -> None:
        assert self._wake is not None and self._moved is not None
        loop = asyncio.get_running_loop()
        last_read = -READ_GAP_S
        while True:
            with contextlib.suppress(TimeoutError):
                # asyncio.timeout, not wait_for: on 3.11 wait_for can swallow a cancellation
                async with asyncio.timeout(POLL_S):
                    await self._wake.wait()
            await asyncio.sleep(max(0.0, last_read + READ_GAP_S - loop.time()))
            self._wake.clear()
            last_read = loop.time()
            try:
                batch = await run_in_threadpool(self._read, self.seq)
            except SQLAlchemyError as exc:  # streams wait; nothing is lost, only late
                log.warning("change feed: database not readable: %s", exc)
                continue
            except Exception:  # a row that does not serialise must not end every stream
                log.exception("change feed: changes after %d not read", self.seq)
                continue
            if batch.seq < self.seq:  # the counter went back: an emptied or restored database
                log.warning("change feed: sequence went back from %d to %d", self.seq,
                            batch.seq)
                self.batches.clear()
            elif batch.seq == self.seq:
                continue
            else:
                self.batches.append(batch)
            async with self._moved:
                self.seq = batch.seq
                self._moved.notify_all()

    async def _listen_redis(self) -> None:
        from redis.asyncio import Redis
        from redis.exceptions import RedisError

        while True:
            client = Redis.from_url(self.settings.redis_url, socket_connect_timeout=2.0)
            try:
                async with client.pubsub() as pubsub:
                    await pubsub.subscribe(changes.REDIS_CHANNEL)
                    self.listening.add("redis")
                    self.poke()  # whatever was published while this was not listening
                    async for message in pubsub.listen():
                        if message.get("type") == "message":
                            self.poke()
            except (RedisError, OSError) as exc:
                log.info("change feed: Redis listener: %s", exc)
            finally:
                self.listening.discard("redis")
                with contextlib.suppress(Exception):
                    await client.aclose()
            await asyncio.sleep(RECONNECT_S)

    async def _listen_postgres(self) -> None:
        import psycopg

        url = make_url(self.settings.resolved_database_url).set(drivername="postgresql")
        conninfo = url.render_as_string(hide_password=False)
        while True:
            try:
                async with await psycopg.AsyncConnection.connect(
                        conninfo, autocommit=True, connect_timeout=5) as connection:
                    await connection.execute(f"LISTEN {changes.POSTGRES_CHANNEL}")
                    self.listening.add("postgres")
                    self.poke()
                    async for _ in connection.notifies():
                        self.poke()
            except (psycopg.Error, OSError) as exc:
                log.info("change feed: Postgres listener: %s", exc)
            finally:
                self.listening.discard("postgres")
            await asyncio.sleep(RECONNECT_S)


def changes_on_postgres(settings: Settings) -> bool:
    return make_url(settings.resolved_database_url).get_backend_name() == "postgresql"
