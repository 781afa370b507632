"""Replays: decode an elite (uploaded, or one of a run's) and run it on chosen episodes.

A replay is a job for a worker (``worker.tasks.replay``); on a server without a queue it runs in
the API process's thread pool after the response. Its status, returns and video are read back
with GET.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Request, Response, status

from ... import api_player, crud
from ...deps import MAX_ID, ReadAccess, SessionDep, SettingsDep, WriteAccess
from ...exceptions import NotFoundError
from ...models import Replay
from ...queue import admitter
from ...schemas import ReplayCreate, ReplayPublic
from ...settings import API_PREFIX
from ..responses import errors

router = APIRouter(prefix="/replays", tags=["replays"])
ReplayId = Annotated[int, Path(ge=1, le=MAX_ID)]


def _public(replay: Replay) -> ReplayPublic:
    returns = replay.returns
    matches = None
    if returns is not None and replay.recorded_returns is not None:
        matches = returns == replay.recorded_returns
    return ReplayPublic(
        id=replay.id, run_id=replay.run_id, generation=(replay.document or {}).get("generation"),
        status=replay.status, seeds=replay.seeds,
        returns=returns, recorded_returns=replay.recorded_returns, matches_recorded=matches,
        mean_return=sum(returns) / len(returns) if returns else None, frames=replay.frames,
        error=replay.error, created_at=replay.created_at, finished_at=replay.finished_at,
        video_frames=replay.video_frames,
        video_url=f"{API_PREFIX}/replays/{replay.id}/video.gif" if replay.video_frames else None)


@router.post("", response_model=ReplayPublic, status_code=status.HTTP_202_ACCEPTED,
             dependencies=[WriteAccess], responses=errors(404, 409))
def create_replay(body: ReplayCreate, request: Request, session: SessionDep,
                  settings: SettingsDep, background: BackgroundTasks) -> ReplayPublic:
    replay = crud.create_replay(session, body, settings, admitter(settings))
    api_player.hand_out(settings, request.app.state.sessions, background, replay)
    return _public(replay)


@router.get("/{replay_id}", response_model=ReplayPublic, dependencies=[ReadAccess])
def get_replay(replay_id: ReplayId, session: SessionDep) -> ReplayPublic:
    return _public(crud.get_replay(session, replay_id))


@router.get("/{replay_id}/video.gif", dependencies=[ReadAccess],
            responses={200: {"content": {"image/gif": {}}}})
def replay_video(replay_id: ReplayId, session: SessionDep) -> Response:
    video = crud.get_replay(session, replay_id).video
    if video is None:
        raise NotFoundError(f"replay {replay_id} has no video (not finished, or not rendered)",
                            field="replay_id")
    return Response(video, media_type="image/gif",
                    headers={"Cache-Control": "public, max-age=86400"})
