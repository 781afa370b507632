"""Tests of a run's elites: ask for a test of any generation's elite on fresh seeds, list a
run's tests, read one. A test is played as a replay (on the queue; by the API itself without
one) and stored once per (run, generation, episodes): asking again returns the same test."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, BackgroundTasks, Path, Request, status

from ... import api_player, crud
from ...deps import MAX_ID, ReadAccess, RunId, SessionDep, SettingsDep, WriteAccess
from ...models import EliteTest
from ...queue import admitter
from ...schemas import EliteTestCreate, EliteTestPublic
from ..responses import errors

router = APIRouter(prefix="/runs/{run_id}/tests", tags=["tests"])
TestId = Annotated[int, Path(ge=1, le=MAX_ID, description="The test's id.")]


def _public(session, test: EliteTest) -> EliteTestPublic:
    replay = test.replay
    elite = crud.get_elite(session, test.run_id, test.generation)
    return EliteTestPublic(
        id=test.id, run_id=test.run_id, generation=test.generation, episodes=test.episodes,
        status=replay.status, mean=test.mean, returns=replay.returns, seeds=replay.seeds,
        frames=replay.frames, error=replay.error,
        replay_id=replay.id, validation_mean=elite.validation_mean,
        created_at=test.created_at, finished_at=replay.finished_at)


@router.post("", response_model=EliteTestPublic, status_code=status.HTTP_202_ACCEPTED,
             dependencies=[WriteAccess], responses=errors(404, 409))
def create_test(run_id: RunId, body: EliteTestCreate, request: Request, session: SessionDep,
                settings: SettingsDep, background: BackgroundTasks) -> EliteTestPublic:
    test, new = crud.request_elite_test(session, run_id, body.generation, body.episodes,
                                        settings, admitter(settings))
    if new:
        api_player.hand_out(settings, request.app.state.sessions, background, test.replay)
    return _public(session, test)


@router.get("", response_model=list[EliteTestPublic], dependencies=[ReadAccess])
def list_tests(run_id: RunId, session: SessionDep) -> list[EliteTestPublic]:
    return [_public(session, t) for t in crud.run_elite_tests(session, run_id)]


@router.get("/{test_id}", response_model=EliteTestPublic, dependencies=[ReadAccess])
def get_test(run_id: RunId, test_id: TestId, session: SessionDep) -> EliteTestPublic:
    return _public(session, crud.get_elite_test_by_id(session, run_id, test_id))
