"""Live streams (Server-Sent Events) of a run's generations and status, and of the run list.

The database is the source of truth, written by workers in other processes and machines, so
the streams poll it (every ``POLL_SECONDS``) rather than listening to one process's memory: a
client sees every stored generation, in order, whichever worker stored it.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator

from fastapi import APIRouter, Query, Request
from fastapi.responses import StreamingResponse
from sqlalchemy import select
from starlette.concurrency import run_in_threadpool

from ... import crud
from ...deps import MAX_ID, ReadAccess, RunId
from ...models import Run
from ...schemas import RunPublic
from ...status import FINISHED

router = APIRouter(tags=["events"])
POLL_SECONDS = 0.5
KEEPALIVE_POLLS = 30
STREAM_FIELDS = ("index", "frames_total", "fitness_max", "fitness_mean", "fitness_median",
                 "elite_validation_mean", "elite_validation_std", "evaluation_wall_s",
                 "validation_wall_s", "decode_wall_s", "summary", "layer_scales", "created_at")


def _sse(event: str, data: object) -> str:
    return f"event: {event}\ndata: {json.dumps(data, default=str)}\n\n"


@router.get("/runs/{run_id}/events", dependencies=[ReadAccess],
            responses={200: {"content": {"text/event-stream": {}}}})
async def run_events(request: Request, run_id: RunId,
                     since: int = Query(-1, ge=-1, le=MAX_ID,
                                       description="Last generation already seen.")
                     ) -> StreamingResponse:
    factory = request.app.state.sessions

    def poll(last: int) -> tuple[str, list[dict]]:
        with factory() as session:
            run = crud.get_run(session, run_id)
            items, _, _ = crud.list_generations(session, run_id, since=last,
                                                fields=STREAM_FIELDS)
            return run.status, items

    await run_in_threadpool(poll, since)  # 404 before the stream starts

    async def stream() -> AsyncIterator[str]:
        last, status, idle = since, None, 0
        while not await request.is_disconnected():
            current, items = await run_in_threadpool(poll, last)
            for item in items:
                yield _sse("generation", item)
                last = item["index"]
            if current != status:
                status = current
                yield _sse("status", {"id": run_id, "status": current})
            if current in FINISHED and not items:
                yield _sse("end", {"id": run_id, "status": current})
                return
            idle = 0 if items else idle + 1
            if idle >= KEEPALIVE_POLLS:
                idle = 0
                yield ": keep-alive\n\n"
            await asyncio.sleep(POLL_SECONDS)

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache"})


@router.get("/runs-events", dependencies=[ReadAccess],
            responses={200: {"content": {"text/event-stream": {}}}})
async def run_list_events(request: Request) -> StreamingResponse:
    """Every run whose status or progress changes, as it changes (after a first 'ready')."""
    factory = request.app.state.sessions

    def poll() -> dict[int, dict]:
        with factory() as session:
            return {r.id: RunPublic.model_validate(r).model_dump(mode="json", exclude={"config"})
                    for r in session.scalars(select(Run).order_by(Run.id))}

    async def stream() -> AsyncIterator[str]:
        seen = await run_in_threadpool(poll)
        yield _sse("ready", {"runs": len(seen)})
        while not await request.is_disconnected():
            await asyncio.sleep(POLL_SECONDS)
            current = await run_in_threadpool(poll)
            for run_id, row in current.items():
                if seen.get(run_id) != row:
                    yield _sse("run", row)
            for run_id in seen.keys() - current.keys():
                yield _sse("deleted", {"id": run_id})
            seen = current

    return StreamingResponse(stream(), media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache"})
