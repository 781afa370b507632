"""Runs: create (from a config or a preset, k seeds at once), list, get, edit, delete, control."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, Response, status

from worker.evolution.registry import ALGORITHM_NAMES, ENCODINGS

from ... import crud, queue, telemetry, webhooks
from ...deps import MAX_ID, ReadAccess, RunId, SessionDep, SettingsDep, WriteAccess
from ...schemas import (
    RunCheckPublic,
    RunCreate,
    RunCreated,
    RunList,
    RunLogLine,
    RunProgressPublic,
    RunPublic,
    RunSortKey,
    RunUpdate,
)
from ...status import RunStatus
from ..responses import errors

router = APIRouter(prefix="/runs", tags=["runs"])
# Beside /runs, not under it: /runs/{run_id} takes GET, PATCH and DELETE, and a check must not
# look like a run to them (like /runs-events).
checks = APIRouter(tags=["runs"])
MAX_PAGE = 500


@router.post("", response_model=RunCreated, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess])
def create_run(body: RunCreate, session: SessionDep, settings: SettingsDep) -> RunCreated:
    runs = crud.create_runs(session, body, settings, queue.admitter(settings))
    for run in runs:
        queue.enqueue_start(settings, run.id, run.config.get("numerics"))
    first = RunPublic.model_validate(runs[0])
    cost = crud.cost_estimate(session, crud.stored_config(runs[0]),
                              queue.live_workers(settings), repeats=len(runs),
                              exclude=[r.id for r in runs])
    return RunCreated(**first.model_dump(), siblings=[r.id for r in runs], estimate=cost)


@checks.post("/runs-check", response_model=RunCheckPublic, dependencies=[ReadAccess])
def check_run(body: RunCreate, session: SessionDep, settings: SettingsDep) -> RunCheckPublic:
    """Check a create body without creating anything: the full config, the genome's and the
    policy's sizes, the expected cost (timed by this installation's measured speed and its
    live workers), and the warnings (the form asks as one types)."""
    return crud.check_run(session, body, settings, queue.live_workers(settings),
                          queue.admitter(settings))


@router.get("", response_model=RunList, dependencies=[ReadAccess])
def list_runs(
    session: SessionDep,
    status: RunStatus | None = None,
    env: str | None = Query(None, max_length=64, description="Runs whose env id contains "
                            "this text, in any case (frostbite finds ALE/Frostbite-v5)."),
    algorithm: Literal[ALGORITHM_NAMES] | None = None,  # type: ignore[valid-type]
    encoding: Literal[ENCODINGS] | None = None,  # type: ignore[valid-type]
    group: str | None = Query(None, max_length=200),
    tag: str | None = Query(None, max_length=64),
    q: str | None = Query(None, max_length=200, description="Runs whose name contains this "
                          "text, in any case."),
    archived: Literal["false", "true", "any"] = Query(
        "false", description="false: runs not archived (the default view); true: only the "
        "archived; any: both."),
    sort: RunSortKey = "id",
    order: Literal["asc", "desc"] = "desc",
    limit: int = Query(50, ge=1, le=MAX_PAGE),
    offset: int = Query(0, ge=0, le=MAX_ID),
) -> RunList:
    items, total = crud.list_runs(session, status=status, env=env, algorithm=algorithm,
                                  encoding=encoding, group=group, tag=tag, q=q,
                                  archived={"false": False, "true": True, "any": None}[
                                      archived], sort=sort,
                                  order=order, limit=limit, offset=offset)
    return RunList(items=[RunPublic.model_validate(r) for r in items], total=total,
                   limit=limit, offset=offset)


@router.get("/{run_id}", response_model=RunPublic, dependencies=[ReadAccess])
def get_run(run_id: RunId, session: SessionDep) -> RunPublic:
    return RunPublic.model_validate(crud.get_run(session, run_id))


@router.get("/{run_id}/log", response_model=list[RunLogLine], dependencies=[ReadAccess])
def run_log(run_id: RunId, session: SessionDep, settings: SettingsDep,
            limit: int = Query(200, ge=1, le=telemetry.RUN_LOG_KEEP,
                               description="The newest lines to give (oldest first).")
            ) -> list[RunLogLine]:
    """What the workers did with the run, a line each (kept in Redis: recent, a courtesy; the
    database holds the results)."""
    crud.get_run(session, run_id)
    return [RunLogLine.model_validate(line)
            for line in telemetry.run_log(settings, run_id, limit)]


@router.get("/{run_id}/progress", response_model=RunProgressPublic, dependencies=[ReadAccess])
def run_progress(run_id: RunId, session: SessionDep, settings: SettingsDep
                 ) -> RunProgressPublic:
    """Inside a generation: episodes and chunks done of the phase playing now, and its live
    frames/s (what the workers playing it said in the last seconds)."""
    playing = queue.chunks_playing(settings, run_id)
    return RunProgressPublic.model_validate(crud.phase_progress(session, run_id, playing))


@router.patch("/{run_id}", response_model=RunPublic, dependencies=[WriteAccess])
def update_run(run_id: RunId, body: RunUpdate, session: SessionDep) -> RunPublic:
    return RunPublic.model_validate(crud.update_run(session, run_id, body))


@router.delete("/{run_id}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[WriteAccess])
def delete_run(run_id: RunId, session: SessionDep, settings: SettingsDep) -> Response:
    crud.delete_run(session, run_id)
    queue.drop_jobs(settings, run_id)  # as for a cancel: no job of it waits on for ever
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post("/{run_id}/cancel", response_model=RunPublic, dependencies=[WriteAccess],
             responses=errors(409))
def cancel_run(run_id: RunId, session: SessionDep, settings: SettingsDep) -> RunPublic:
    run = crud.set_status(session, run_id, RunStatus.CANCELLED)
    queue.drop_jobs(settings, run_id)
    webhooks.announce_end(settings, run)
    return RunPublic.model_validate(run)


@router.post("/{run_id}/pause", response_model=RunPublic, dependencies=[WriteAccess],
             responses=errors(409))
def pause_run(run_id: RunId, session: SessionDep) -> RunPublic:
    """Queued runs pause at once; running ones after the generation in progress."""
    return RunPublic.model_validate(crud.request_pause(session, run_id))


@router.post("/{run_id}/resume", response_model=RunPublic, dependencies=[WriteAccess],
             responses=errors(409))
def resume_run(run_id: RunId, session: SessionDep, settings: SettingsDep) -> RunPublic:
    run = crud.resume(session, run_id)
    queue.enqueue_start(settings, run_id, run.config.get("numerics"))
    return RunPublic.model_validate(run)


@router.post("/{run_id}/clone", response_model=RunPublic, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess], responses=errors(409))
def clone_run(run_id: RunId, session: SessionDep, settings: SettingsDep) -> RunPublic:
    clone = crud.clone_run(session, run_id, queue.admitter(settings))
    queue.enqueue_start(settings, clone.id, clone.config.get("numerics"))
    return RunPublic.model_validate(clone)
