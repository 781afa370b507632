"""Replays: decode an elite (uploaded, or one of a run's) and run it on chosen episodes.

Until the job queue takes them over, a replay runs in the API process's thread pool, after
the response; its status and returns are then read back with GET.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Request, status
from sqlalchemy.orm import Session, sessionmaker

from ... import crud
from ...deps import MAX_ID, ReadAccess, SessionDep, SettingsDep, WriteAccess
from ...models import Replay
from ...schemas import ReplayCreate, ReplayPublic

router = APIRouter(prefix="/replays", tags=["replays"])
ReplayId = Annotated[int, Path(ge=1, le=MAX_ID)]


def _public(replay: Replay) -> ReplayPublic:
    returns = replay.returns
    matches = None
    if returns is not None and replay.recorded_returns is not None:
        matches = returns == replay.recorded_returns
    return ReplayPublic(
        id=replay.id, run_id=replay.run_id, status=replay.status, seeds=replay.seeds,
        returns=returns, recorded_returns=replay.recorded_returns, matches_recorded=matches,
        mean_return=sum(returns) / len(returns) if returns else None, frames=replay.frames,
        error=replay.error, created_at=replay.created_at, finished_at=replay.finished_at)


def run_replay(sessions: sessionmaker[Session], replay_id: int) -> None:
    """Decode and evaluate; the outcome, or the error, is stored on the replay."""
    from worker.evolution.elite_file import EliteDocument
    from worker.evolution.evaluation import Evaluator

    with sessions() as session:
        replay = crud.get_replay(session, replay_id)
        document = EliteDocument.model_validate(replay.document)
        seeds = list(replay.seeds)
    try:
        evaluator = Evaluator(document.config, cache_bytes=0)
        result = evaluator.evaluate([document.genome_object()], [seeds])
        evaluator.close()
    except Exception as exc:  # stored on the replay, where the client reads it
        with sessions() as session:
            crud.finish_replay(session, replay_id, error=f"{type(exc).__name__}: {exc}")
        return
    with sessions() as session:
        crud.finish_replay(session, replay_id, returns=result.returns[0], frames=result.frames)


@router.post("", response_model=ReplayPublic, status_code=status.HTTP_202_ACCEPTED,
             dependencies=[WriteAccess])
def create_replay(body: ReplayCreate, request: Request, session: SessionDep,
                  settings: SettingsDep, background: BackgroundTasks) -> ReplayPublic:
    replay = crud.create_replay(session, body, settings)
    background.add_task(run_replay, request.app.state.sessions, replay.id)
    return _public(replay)


@router.get("/{replay_id}", response_model=ReplayPublic, dependencies=[ReadAccess])
def get_replay(replay_id: ReplayId, session: SessionDep) -> ReplayPublic:
    return _public(crud.get_replay(session, replay_id))
