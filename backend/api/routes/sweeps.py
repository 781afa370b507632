"""Sweeps: check, create, list, get (its points scored, live), pause, resume and cancel as a
whole. Its runs are ordinary runs: the runs routes control them one by one too."""

from __future__ import annotations

from fastapi import APIRouter, BackgroundTasks, Query, Request, status

from ... import api_player, crud, queue, webhooks
from ...deps import MAX_ID, ReadAccess, SessionDep, SettingsDep, SweepId, WriteAccess
from ...exceptions import InvalidTransitionError
from ...models import Sweep
from ...schemas import (
    SweepCheckPublic,
    SweepCreate,
    SweepEstimate,
    SweepList,
    SweepPointSpec,
    SweepPublic,
    SweepSummary,
)
from ...settings import Settings
from ..responses import errors

router = APIRouter(prefix="/sweeps", tags=["sweeps"])
# Beside /sweeps, as /runs-check is beside /runs: a check is not a sweep to /sweeps/{id}.
checks = APIRouter(tags=["sweeps"])
MAX_PAGE = 200


def _summary(sweep: Sweep, counts: dict[str, int]) -> dict:
    return {"id": sweep.id, "name": sweep.name, "status": crud.sweep_status(sweep, counts),
            "fields": [f["field"] for f in sweep.spec["fields"]], "mode": sweep.spec["mode"],
            "seeds": sweep.seeds, "parallel": sweep.parallel, "runs": counts,
            "created_at": sweep.created_at, "cancelled_at": sweep.cancelled_at}


def _public(session, sweep: Sweep, settings: Settings, request: Request,
            background: BackgroundTasks) -> SweepPublic:
    """The sweep with its points scored: the tests its completed runs are scored by, asked for
    where missing, go to players from here."""
    counts = crud.status_counts(session, [sweep.id])[sweep.id]
    points, asked = crud.sweep_points(session, sweep, settings, queue.admitter(settings))
    for replay in asked:
        api_player.hand_out(settings, request.app.state.sessions, background, replay)
    return SweepPublic(**_summary(sweep, counts), spec=sweep.spec,
                       estimate=SweepEstimate.model_validate(sweep.estimate), **points)


@checks.post("/sweeps-check", response_model=SweepCheckPublic, dependencies=[ReadAccess])
def check_sweep(body: SweepCreate, session: SessionDep, settings: SettingsDep
                ) -> SweepCheckPublic:
    """The points and the cost a sweep would have, with the checks a create makes (every
    point's config, the server's limits, the caps), storing nothing."""
    points, cost = crud.check_sweep(session, body, settings, queue.live_workers(settings),
                                    queue.admitter(settings))
    return SweepCheckPublic(points=[SweepPointSpec(index=i, values=v,
                                                   group=crud.group_name(None, i, v))
                                    for i, v in enumerate(points)], estimate=cost)


@router.post("", response_model=SweepPublic, status_code=status.HTTP_201_CREATED,
             dependencies=[WriteAccess])
def create_sweep(body: SweepCreate, session: SessionDep, settings: SettingsDep,
                 request: Request, background: BackgroundTasks) -> SweepPublic:
    sweep, queued = crud.create_sweep(session, body, settings, queue.live_workers(settings),
                                      queue.admitter(settings))
    for run in queued:
        queue.enqueue_start(settings, run.id, run.config.get("numerics"))
    return _public(session, sweep, settings, request, background)


@router.get("", response_model=SweepList, dependencies=[ReadAccess])
def list_sweeps(session: SessionDep, limit: int = Query(50, ge=1, le=MAX_PAGE),
                offset: int = Query(0, ge=0, le=MAX_ID)) -> SweepList:
    items, total = crud.list_sweeps(session, limit, offset)
    counts = crud.status_counts(session, [s.id for s in items])
    return SweepList(items=[SweepSummary(**_summary(s, counts[s.id])) for s in items],
                     total=total)


@router.get("/{sweep_id}", response_model=SweepPublic, dependencies=[ReadAccess])
def get_sweep(sweep_id: SweepId, session: SessionDep, settings: SettingsDep,
              request: Request, background: BackgroundTasks) -> SweepPublic:
    return _public(session, crud.get_sweep(session, sweep_id), settings, request, background)


@router.post("/{sweep_id}/cancel", response_model=SweepPublic, dependencies=[WriteAccess],
             responses=errors(409))
def cancel_sweep(sweep_id: SweepId, session: SessionDep, settings: SettingsDep,
                 request: Request, background: BackgroundTasks) -> SweepPublic:
    """Cancel every run of the sweep not finished, waiting ones included; finished runs and
    their results stay."""
    sweep, cancelled = crud.cancel_sweep(session, sweep_id)
    for run in cancelled:
        queue.drop_jobs(settings, run.id)
        webhooks.announce_end(settings, run)
    return _public(session, sweep, settings, request, background)


@router.post("/{sweep_id}/pause", response_model=SweepPublic, dependencies=[WriteAccess],
             responses=errors(409))
def pause_sweep(sweep_id: SweepId, session: SessionDep, settings: SettingsDep,
                request: Request, background: BackgroundTasks) -> SweepPublic:
    """Start none of its waiting runs; its queued runs pause at once, its running ones after
    their generation in progress."""
    sweep, playing = crud.pause_sweep(session, sweep_id)
    for run in playing:
        try:
            crud.request_pause(session, run.id)
        except InvalidTransitionError:  # it finished meanwhile
            session.rollback()
    return _public(session, sweep, settings, request, background)


@router.post("/{sweep_id}/resume", response_model=SweepPublic, dependencies=[WriteAccess],
             responses=errors(409))
def resume_sweep(sweep_id: SweepId, session: SessionDep, settings: SettingsDep,
                 request: Request, background: BackgroundTasks) -> SweepPublic:
    sweep, paused = crud.resume_sweep(session, sweep_id)
    for run in paused:
        try:
            crud.resume(session, run.id)
        except InvalidTransitionError:  # cancelled meanwhile
            session.rollback()
            continue
        queue.enqueue_start(settings, run.id, run.config.get("numerics"))
    return _public(session, sweep, settings, request, background)
