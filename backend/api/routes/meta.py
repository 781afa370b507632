"""Health, presets, the supported environments and the config's JSON schema."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any, get_args

from fastapi import APIRouter, Request
from sqlalchemy import text

from worker.evolution.config import RunConfig
from worker.evolution.environments import ENVIRONMENTS
from worker.evolution.presets import PRESETS
from worker.evolution.registry import ALGORITHMS, ENCODINGS

from ... import crud, stalls
from ...deps import ReadAccess, SessionDep, SettingsDep
from ...queue_status import status as read_queue
from ...schemas import (
    CURVE_FIELDS,
    GENERATION_FIELDS,
    AlgorithmPublic,
    ContractsPublic,
    EnvironmentPublic,
    HealthPublic,
    PresetPublic,
    RunSortKey,
    StreamsPublic,
)
from ...status import ACTIVE, FINISHED, REPLAY_FINISHED, TRANSITIONS, ReplayStatus, RunStatus

router = APIRouter(tags=["meta"])


def _version() -> str:
    try:
        return version("hne-lab")
    except PackageNotFoundError:
        return "unknown"


@router.get("/health", response_model=HealthPublic)
def health(session: SessionDep, request: Request) -> HealthPublic:
    try:
        session.execute(text("SELECT 1"))
        database = "ok"
    except Exception as exc:  # the health check reports the failure instead of raising it
        database = f"error: {type(exc).__name__}"
    feed = request.app.state.feed
    streams = StreamsPublic(open=feed.streams, max=feed.settings.max_streams, seq=feed.seq,
                            sources=feed.sources, listening=sorted(feed.listening))
    return HealthPublic(status="ok" if database == "ok" else "degraded", database=database,
                        version=_version(), streams=streams)


@router.get("/presets", response_model=list[PresetPublic], dependencies=[ReadAccess])
def presets() -> list[PresetPublic]:
    return [PresetPublic(name=p.name, description=p.description,
                         validation_split=p.validation_split, config=p.config)
            for p in PRESETS.values()]


@router.get("/environments", response_model=list[EnvironmentPublic], dependencies=[ReadAccess])
def environments() -> list[EnvironmentPublic]:
    return [EnvironmentPublic(id=s.id, family=s.family, observation_shape=list(
        s.observation_shape), discrete=s.discrete, action_size=s.action_size,
        action_low=s.action_low, action_high=s.action_high,
        max_episode_steps=s.max_episode_steps,
        default_episode_frames=s.default_episode_frames, frame_skip=s.frame_skip,
        options={k: t.__name__ for k, t in s.options.items()}, description=s.description)
        for s in ENVIRONMENTS.values()]


@router.get("/queue", dependencies=[ReadAccess])
def queue_status(settings: SettingsDep, session: SessionDep) -> dict[str, Any]:
    """Workers (name, host, state, current job, last heartbeat), queue lengths, failed jobs,
    and every active run with how long it has stored nothing, and whether it is stalled."""
    body = read_queue(settings)
    body["runs"] = stalls.judge(crud.active_progress(session), body)
    return body


@router.get("/contracts", response_model=ContractsPublic, dependencies=[ReadAccess])
def contracts() -> ContractsPublic:
    order = list(RunStatus)
    return ContractsPublic(
        statuses=order, finished=[s for s in order if s in FINISHED],
        active=[s for s in order if s in ACTIVE],
        transitions={s: [t for t in order if t in TRANSITIONS[s]] for s in order},
        replay_statuses=list(ReplayStatus),
        replay_finished=[s for s in ReplayStatus if s in REPLAY_FINISHED],
        sort_keys=list(get_args(RunSortKey)), curve_fields=list(CURVE_FIELDS),
        sort_fields={key: column.key for key, column in crud.SORTABLE.items()},
        generation_fields=list(GENERATION_FIELDS),
        algorithms=[AlgorithmPublic(name=s.name, title=s.title, label=s.label,
                                    description=s.description, section=s.section,
                                    unused=list(s.unused)) for s in ALGORITHMS.values()],
        encodings=list(ENCODINGS))


@router.get("/schema/config", dependencies=[ReadAccess])
def config_schema() -> dict[str, Any]:
    return RunConfig.model_json_schema()
