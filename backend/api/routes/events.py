"""Live streams (Server-Sent Events) of a run's generations and status, and of the run list.

Both follow this process's change feed (backend/feed.py) rather than polling the database
per client: a per-run stream reads its run's new rows only when that run moved, the run-list
stream sends the rows the feed rendered once for every client. Each event carries an ``id``
that a browser sends back as ``Last-Event-ID`` when it reconnects, and the stream resumes
there from the database: a generation's index on a run's stream, the change sequence on the
run list's.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask
from starlette.concurrency import run_in_threadpool

from ... import changes, crud
from ...deps import MAX_ID, ReadAccess, RunId
from ...exceptions import NotFoundError
from ...feed import Batch, ChangeFeed, Slot, read_batch, sse
from ...schemas import CURVE_FIELDS
from ...status import FINISHED
from ..responses import errors

router = APIRouter(tags=["events"])
KEEPALIVE_S = 15.0  # a comment this often keeps proxies from closing an idle stream
STREAM_RESPONSES = {200: {"content": {"text/event-stream": {}}}, **errors(503)}
LastEventId = Annotated[int | None, Header(
    ge=-1, le=2**62, description="Sent by a reconnecting browser: the id of the last event "
    "it received. The stream resumes after it.")]


def _response(stream: AsyncIterator[str], slot: Slot) -> StreamingResponse:
    return StreamingResponse(stream, media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
                             background=BackgroundTask(slot.release))


@router.get("/runs/{run_id}/events", dependencies=[ReadAccess], responses=STREAM_RESPONSES)
async def run_events(request: Request, run_id: RunId,
                     since: int = Query(-1, ge=-1, le=MAX_ID,
                                       description="Last generation already seen."),
                     last_event_id: LastEventId = None) -> StreamingResponse:
    """The run's generations as they are stored (id: the index), its status when it changes,
    'progress' when it stored something else (a chunk), and 'end' once it has finished."""
    feed: ChangeFeed = request.app.state.feed
    factory = request.app.state.sessions

    def poll(last: int) -> tuple[str, list[dict]]:
        with factory() as session:
            run = crud.get_run(session, run_id)
            items, _, _ = crud.list_generations(session, run_id, since=last,
                                                fields=CURVE_FIELDS)
            return run.status, items

    start = since if last_event_id is None else max(since, last_event_id)
    cursor = feed.seq  # taken before the first read: nothing after it can be missed
    first = await run_in_threadpool(poll, start)  # a 404 before the stream starts
    slot = await feed.admit()

    async def stream() -> AsyncIterator[str]:
        nonlocal cursor
        last, status, (current, items) = start, None, first
        try:
            while True:
                for item in items:
                    yield sse("generation", item, item["index"])
                    last = item["index"]
                if current != status:
                    status = current
                    yield sse("status", {"id": run_id, "status": current})
                elif not items:
                    yield sse("progress", {"id": run_id, "seq": cursor})
                if current in FINISHED:  # read after its generations: none can follow
                    yield sse("end", {"id": run_id, "status": current})
                    return
                while True:  # until this run moved
                    batches = await feed.wait(cursor, KEEPALIVE_S)
                    if batches is None:  # further behind than the feed keeps: read anyway
                        cursor = feed.seq
                        break
                    if not batches:
                        yield ": keep-alive\n\n"
                        continue
                    cursor = batches[-1].seq
                    if any(run_id in batch.moved for batch in batches):
                        break
                try:
                    current, items = await run_in_threadpool(poll, last)
                except NotFoundError:
                    yield sse("deleted", {"id": run_id})
                    return
        finally:
            slot.release()

    return _response(stream(), slot)


@router.get("/runs-events", dependencies=[ReadAccess], responses=STREAM_RESPONSES)
async def run_list_events(request: Request,
                          last_event_id: LastEventId = None) -> StreamingResponse:
    """Every run that changes, as it changes (id: the change sequence), and every run deleted.

    Without Last-Event-ID it starts with 'ready' (how many runs there are, and the sequence
    now); with it, it first sends every run that changed after that id (its latest row) and
    every run deleted since, then follows."""
    feed: ChangeFeed = request.app.state.feed
    factory = request.app.state.sessions

    def snapshot() -> tuple[int, int]:
        """How many runs there are and the sequence they are counted at, in one read: the
        feed may not yet have heard of a commit the count includes (a publish in flight)."""
        with factory() as session:
            return changes.run_count(session), changes.current_seq(session)

    def stored_after(after: int) -> Batch:
        with factory() as session:
            return read_batch(session, after)

    slot = await feed.admit()

    async def stream() -> AsyncIterator[str]:
        try:
            if last_event_id is None:
                runs, stored = await run_in_threadpool(snapshot)
                cursor = max(feed.seq, stored)
                yield sse("ready", {"runs": runs, "seq": cursor}, cursor)
            else:
                cursor = max(last_event_id, 0)
            while True:
                batches = await feed.wait(cursor, KEEPALIVE_S)
                if batches is None:  # a reconnect from further back: from the database
                    batches = [await run_in_threadpool(stored_after, cursor)]
                elif not batches:
                    yield ": keep-alive\n\n"
                for batch in batches:
                    for event in batch.events:
                        yield event
                    cursor = batch.seq
        finally:
            slot.release()

    return _response(stream(), slot)
