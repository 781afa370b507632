"""All reads and writes of the database. The crud layer owns the commits."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np
from pydantic import ValidationError
from sqlalchemy import delete, func, or_, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, load_only

from worker.evolution.config import RunConfig, _deep_merge
from worker.evolution.cost import CostEstimate, estimate
from worker.evolution.elite_file import EliteDocument, RecordedEpisodes, load_elite
from worker.evolution.presets import PRESETS
from worker.evolution.reports import GenerationReport, TestReport
from worker.evolution.sizes import parameter_counts, size_warnings

from .exceptions import (
    ConfigValidationError,
    InvalidRequestError,
    InvalidTransitionError,
    LimitExceededError,
    NotFoundError,
    NotReadyError,
)
from .models import ChunkResult, Elite, Generation, Replay, Run, WeightStat
from .schemas import (
    GENERATION_FIELDS,
    ReplayCreate,
    RunCheckPublic,
    RunCreate,
    RunUpdate,
)
from .settings import Settings
from .status import FINISHED, RunStatus, check_transition

SORTABLE = {"id": Run.id, "created_at": Run.created_at, "name": Run.name,
            "best_score": Run.best_score, "frames_total": Run.frames_total,
            "status": Run.status, "env": Run.env_id}


# -- runs ---------------------------------------------------------------------------------

def resolve_config(preset: str | None, overrides: dict[str, Any] | None) -> RunConfig:
    """A preset (or the defaults) with overrides merged in, as a new run stores it (every
    'unset: auto' field given its value); pydantic errors name the field."""
    if preset is not None and preset not in PRESETS:
        raise InvalidRequestError(f"preset: unknown preset {preset!r} (known: "
                                  f"{', '.join(PRESETS)})", field="preset")
    base = PRESETS[preset].config.model_dump() if preset else RunConfig().model_dump()
    try:
        return RunConfig.model_validate(_deep_merge(base, overrides or {})).resolved()
    except ValidationError as exc:
        raise ConfigValidationError([
            {"field": ".".join(["config", *(str(p) for p in e["loc"])]), "message": e["msg"],
             "type": e["type"]} for e in exc.errors()]) from None


def _check_limits(config: RunConfig, settings: Settings, repeats: int) -> None:
    if config.population_size > settings.max_population:
        raise LimitExceededError(f"config.population_size: at most {settings.max_population} "
                                 "on this server", field="config.population_size")
    if config.max_generations > settings.max_generations:
        raise LimitExceededError(f"config.max_generations: at most {settings.max_generations} "
                                 "on this server", field="config.max_generations")
    if repeats > settings.max_repeats:
        raise LimitExceededError(f"repeats: at most {settings.max_repeats} on this server",
                                 field="repeats")


def _new_run(config: RunConfig, name: str, group: str | None, tags: list[str],
             notes: str) -> Run:
    genome_size, policy_params = parameter_counts(config)
    return Run(name=name, status=RunStatus.QUEUED, algorithm=config.algorithm,
               encoding=config.encoding, env_id=config.env.id,
               config=config.model_dump(mode="json"), seed=config.seed, group_name=group,
               tags=tags, notes=notes, generations_done=0, frames_total=0,
               genome_size=genome_size, policy_params=policy_params)


SPEED_GENERATIONS = 200  # the latest stored generations of an env that its speed is read from


def measured_speed(session: Session, env_id: str) -> float | None:
    """Frames per second per worker on this installation for ``env_id``: its latest stored
    generations' frames over the worker time they took (None before any)."""
    latest = (select(Generation.frames_generation,
                     (Generation.evaluation_wall_s + Generation.validation_wall_s).label("wall"))
              .join(Run, Run.id == Generation.run_id).where(Run.env_id == env_id)
              .order_by(Generation.id.desc()).limit(SPEED_GENERATIONS).subquery())
    frames, wall = session.execute(select(func.sum(latest.c.frames_generation),
                                          func.sum(latest.c.wall))).one()
    return float(frames) / float(wall) if frames and wall else None


def cost_estimate(session: Session, config: RunConfig, workers: int) -> CostEstimate:
    """The run's expected cost, timed by this installation's measured speed for its env."""
    return estimate(config, measured_speed(session, config.env.id), max(1, workers))


def check_run(session: Session, body: RunCreate, settings: Settings, workers: int
              ) -> RunCheckPublic:
    """What ``create_runs`` would make of this body (the same checks), without storing."""
    config = resolve_config(body.preset, body.config)
    _check_limits(config, settings, body.repeats)
    genome_size, policy_params = parameter_counts(config)
    cost = cost_estimate(session, config, workers)
    return RunCheckPublic(config=config, runs=body.repeats, genome_size=genome_size,
                          policy_params=policy_params, compression=policy_params / genome_size,
                          estimate=cost,
                          warnings=size_warnings(config.encoding, genome_size, policy_params)
                          + cost.warnings)


def create_runs(session: Session, body: RunCreate, settings: Settings) -> list[Run]:
    config = resolve_config(body.preset, body.config)
    _check_limits(config, settings, body.repeats)
    name = body.name or f"{config.algorithm}-{config.encoding}-{config.env.id}"
    group = body.group
    if body.repeats > 1 and group is None:
        group = f"{name}-x{body.repeats}"
    runs = []
    for k in range(body.repeats):
        seeded = config if k == 0 else config.with_overrides({"seed": config.seed + k})
        label = name if body.repeats == 1 else f"{name} (seed {seeded.seed})"
        runs.append(_new_run(seeded, label, group, list(body.tags), body.notes))
    session.add_all(runs)
    session.commit()
    return runs


def stored_config(run: Run) -> RunConfig:
    """The run's config as the engine reads it; a clear 409 if it no longer validates."""
    try:
        return RunConfig.from_stored(run.config)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(["config", *(str(p) for p in first["loc"])])
        raise InvalidTransitionError(
            f"{where}: run {run.id}'s stored config no longer validates ({first['msg']})",
            field=where) from None


def get_run(session: Session, run_id: int) -> Run:
    run = session.get(Run, run_id)
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    return run


def run_status(session: Session, run_id: int) -> str | None:
    """The run's status alone (None if it was deleted): a poll that never loads the state."""
    return session.scalar(select(Run.status).where(Run.id == run_id))


def list_runs(session: Session, *, status: str | None = None, env: str | None = None,
              algorithm: str | None = None, encoding: str | None = None,
              group: str | None = None, tag: str | None = None, sort: str = "id",
              order: str = "desc", limit: int = 50, offset: int = 0
              ) -> tuple[Sequence[Run], int]:
    query = select(Run)
    for column, value in ((Run.status, status), (Run.env_id, env),
                          (Run.algorithm, algorithm), (Run.encoding, encoding),
                          (Run.group_name, group)):
        if value is not None:
            query = query.where(column == value)
    if tag is not None:
        # JSON containment differs between SQLite and Postgres: match the tags in Python.
        ids = [r.id for r in session.scalars(select(Run).options(load_only(Run.id, Run.tags)))
               if tag in (r.tags or [])]
        query = query.where(Run.id.in_(ids))
    column = SORTABLE[sort]
    query = query.order_by(column.desc() if order == "desc" else column.asc(), Run.id.desc())
    total = session.scalar(select(func.count()).select_from(query.order_by(None).subquery()))
    items = session.scalars(query.limit(limit).offset(offset)).all()
    return items, int(total or 0)


def update_run(session: Session, run_id: int, body: RunUpdate) -> Run:
    run = get_run(session, run_id)
    changes = body.model_dump(exclude_unset=True)
    if "group" in changes:
        run.group_name = changes.pop("group")
    for key, value in changes.items():
        if value is not None:
            setattr(run, key, value)
    session.commit()
    return run


def delete_run(session: Session, run_id: int) -> None:
    session.delete(get_run(session, run_id))
    session.commit()


def set_status(session: Session, run_id: int, target: RunStatus,
               error: str | None = None) -> Run:
    run = get_run(session, run_id)
    run.status = check_transition(run.status, target)
    now = datetime.now(UTC)
    if target == RunStatus.RUNNING and run.started_at is None:
        run.started_at = now
    if target in FINISHED:
        run.finished_at = now
    if error is not None:
        run.error = error
    session.commit()
    return run


def clone_run(session: Session, run_id: int) -> Run:
    source = get_run(session, run_id)
    config = stored_config(source)
    clone = _new_run(config, f"{source.name} (clone)", source.group_name, list(source.tags),
                     source.notes)
    session.add(clone)
    session.commit()
    return clone


# -- results ------------------------------------------------------------------------------

def _add_generation(session: Session, run: Run, report: GenerationReport,
                    numerics: dict[str, str] | None) -> Generation:
    s = report.summary
    generation = Generation(
        run_id=run.id, index=report.generation, frames_total=report.frames_total,
        frames_generation=report.frames_generation, frames_evaluation=report.frames_evaluation,
        frames_validation=report.frames_validation, fitness_max=s.max, fitness_mean=s.mean,
        fitness_median=s.median, fitness_std=s.std, summary=s.model_dump(),
        fitness=np.asarray(report.fitness, dtype="<f8").tobytes(),
        elite_validation_mean=report.elite_validation_mean,
        elite_validation_std=report.elite_validation_std, layer_scales=report.layer_scales,
        evaluation_wall_s=report.evaluation_wall_s, validation_wall_s=report.validation_wall_s,
        decode_wall_s=report.decode_wall_s)
    session.add(generation)
    session.add(Elite(run_id=run.id, generation=report.generation, genome=report.elite,
                      validation_mean=report.elite_validation_mean,
                      validation_std=report.elite_validation_std,
                      validation_seeds=report.validation_seeds,
                      validation_returns=report.elite_validation_returns,
                      numerics=numerics or {}))
    for kind, rows in (("policy", report.weight_stats), ("genome", report.genome_stats),
                       ("direct_init", report.direct_init_stats)):
        for stats in rows:
            session.add(WeightStat(run_id=run.id, generation=report.generation, kind=kind,
                                   name=stats.name, stats=stats.model_dump()))
    if run.status == RunStatus.QUEUED:
        run.status = check_transition(run.status, RunStatus.RUNNING)
        run.started_at = datetime.now(UTC)
    run.generations_done = report.generation + 1
    run.frames_total = report.frames_total
    run.last_score = report.elite_validation_mean
    run.best_score = max(run.best_score if run.best_score is not None else -math.inf,
                         report.elite_validation_mean)
    if report.done and run.status == RunStatus.RUNNING and run.config.get("test_episodes", 0) == 0:
        run.status = check_transition(run.status, RunStatus.COMPLETED)
        run.finished_at = datetime.now(UTC)
    return generation


def _add_test(run: Run, report: TestReport) -> None:
    run.test_score = report.test_mean
    if run.status == RunStatus.RUNNING:
        run.status = check_transition(run.status, RunStatus.COMPLETED)
        run.finished_at = datetime.now(UTC)


# -- the queue's bookkeeping --------------------------------------------------------------

def init_state(session: Session, run_id: int, state: dict[str, Any],
               initial_policies: dict[str, Any] | None = None) -> Run:
    """Give a run its initial algorithm state (and generation 0's probe), unless it has one
    already."""
    run = session.scalar(select(Run).where(Run.id == run_id).with_for_update())
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    if run.state is None:
        run.state = state
        run.initial_policies = initial_policies
    if run.status == RunStatus.QUEUED:
        run.status = check_transition(run.status, RunStatus.RUNNING)
        run.started_at = run.started_at or datetime.now(UTC)
    session.commit()
    return run


def store_chunk(session: Session, run_id: int, generation: int, phase: str, chunk: int, *,
                returns: list[list[float]], lengths: list[list[int]], frames: int, steps: int,
                wall_s: float, decode_s: float, worker: str) -> bool:
    """Keep one chunk's results; False if they were stored already (a duplicate job)."""
    session.add(ChunkResult(run_id=run_id, generation=generation, phase=phase, chunk=chunk,
                            returns=returns, lengths=lengths, frames=frames, steps=steps,
                            wall_s=wall_s, decode_s=decode_s, worker=worker))
    return _commit_unless_duplicate(session)


def _commit_unless_duplicate(session: Session) -> bool:
    """Commit; False (and nothing written) when a unique key says it was done already."""
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        return False
    return True


def stored_chunks(session: Session, run_id: int, generation: int, phase: str
                  ) -> dict[int, ChunkResult]:
    rows = session.scalars(select(ChunkResult).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase))
    return {row.chunk: row for row in rows}


def advance_run(session: Session, run_id: int, generation: int, phase: str,
                new_state: dict[str, Any], report: GenerationReport | TestReport | None,
                numerics: dict[str, str] | None = None) -> bool:
    """Move a run past one phase, atomically: new state, its report, its chunks dropped.

    False when the run is no longer in that phase (another gather got there first): the
    caller's duplicate work is dropped, never counted twice.
    """
    run = session.scalar(select(Run).where(Run.id == run_id).with_for_update())
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    state = run.state or {}
    if (state.get("generation"), state.get("phase")) != (generation, phase):
        session.rollback()
        return False
    run.state = new_state
    if isinstance(report, GenerationReport):
        _add_generation(session, run, report, numerics)
    elif isinstance(report, TestReport):
        _add_test(run, report)
    session.execute(delete(ChunkResult).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase))
    if new_state.get("phase") == "done" and run.status == RunStatus.RUNNING:
        run.status = check_transition(run.status, RunStatus.COMPLETED)
        run.finished_at = datetime.now(UTC)
    elif (run.pause_requested and run.status == RunStatus.RUNNING
          and new_state.get("phase") == "evaluate"):  # pause between generations
        run.status = check_transition(run.status, RunStatus.PAUSED)
        run.pause_requested = False
    return _commit_unless_duplicate(session)


def request_pause(session: Session, run_id: int) -> Run:
    """Queued runs pause at once; running ones after the phase in progress."""
    run = get_run(session, run_id)
    if run.status == RunStatus.RUNNING and run.state is not None:
        run.pause_requested = True
        session.commit()
        return run
    return set_status(session, run_id, RunStatus.PAUSED)


def resume(session: Session, run_id: int) -> Run:
    run = set_status(session, run_id, RunStatus.QUEUED)
    run.pause_requested = False
    session.commit()
    return run


def active_runs(session: Session) -> Sequence[Run]:
    """Runs that should have work in the queue."""
    return session.scalars(select(Run).where(Run.status.in_(
        [RunStatus.QUEUED, RunStatus.RUNNING])).order_by(Run.id)).all()


def active_progress(session: Session) -> list[dict[str, Any]]:
    """For each queued or running run: when it last stored anything (a chunk, a generation,
    a status) and how long its slowest stored phase took (None before any is measured)."""
    runs = session.execute(select(Run.id, Run.status, Run.updated_at, Run.started_at).where(
        Run.status.in_([RunStatus.QUEUED, RunStatus.RUNNING])).order_by(Run.id)).all()
    if not runs:
        return []
    ids = [r.id for r in runs]
    chunks = {row[0]: (row[1], row[2]) for row in session.execute(
        select(ChunkResult.run_id, func.max(ChunkResult.created_at), func.max(ChunkResult.wall_s))
        .where(ChunkResult.run_id.in_(ids)).group_by(ChunkResult.run_id))}
    latest = select(Generation.run_id, func.max(Generation.index).label("index")).where(
        Generation.run_id.in_(ids)).group_by(Generation.run_id).subquery()
    phases = {row[0]: max(row[1], row[2]) for row in session.execute(
        select(Generation.run_id, Generation.evaluation_wall_s, Generation.validation_wall_s)
        .join(latest, (Generation.run_id == latest.c.run_id)
              & (Generation.index == latest.c.index)))}
    rows = []
    for run in runs:
        chunk_at, chunk_s = chunks.get(run.id, (None, None))
        stamps = [t for t in (run.updated_at, run.started_at, chunk_at) if t is not None]
        slowest = max([s for s in (phases.get(run.id), chunk_s) if s is not None], default=None)
        rows.append({"run_id": run.id, "status": run.status,
                     "last_progress_at": max(stamps), "slowest_phase_s": slowest})
    return rows


def _generation_dict(row: Mapping[str, Any], fields: Sequence[str]) -> dict[str, Any]:
    out = {name: row[name] for name in fields}
    if "fitness" in out:
        out["fitness"] = np.frombuffer(out["fitness"], dtype="<f8").tolist()
    return out


def list_generations(session: Session, run_id: int, *, since: int | None = None,
                     fields: Sequence[str] | None = None, max_points: int | None = None
                     ) -> tuple[list[dict[str, Any]], int, bool]:
    """Generations after ``since``, optionally only some fields, evenly thinned to at most
    ``max_points`` rows (always keeping the last)."""
    get_run(session, run_id)
    chosen = list(fields) if fields else [f for f in GENERATION_FIELDS if f != "fitness"]
    unknown = [f for f in chosen if f not in GENERATION_FIELDS]
    if unknown:
        raise InvalidRequestError(f"fields: unknown field(s) {', '.join(unknown)} (known: "
                                  f"{', '.join(GENERATION_FIELDS)})", field="fields")
    where = [Generation.run_id == run_id]
    if since is not None:
        where.append(Generation.index > since)
    total = int(session.scalar(select(func.count()).where(*where)) or 0)
    # Plain column rows, not ORM objects: a long run's page reads 1,000-2,000 of them, and
    # building and tracking an object per row cost about a third of the request.
    query = select(*(getattr(Generation, f) for f in dict.fromkeys([*chosen, "index"])))
    query = query.where(*where)
    downsampled = max_points is not None and total > max_points
    if downsampled:
        assert max_points is not None
        step = math.ceil(total / max_points)
        last = session.scalar(select(func.max(Generation.index)).where(*where))
        first = session.scalar(select(func.min(Generation.index)).where(*where))
        query = query.where(or_((Generation.index - first) % step == 0,
                                Generation.index == last))
    rows = session.execute(query.order_by(Generation.index)).mappings().all()
    return [_generation_dict(r, chosen) for r in rows], total, downsampled


def list_elites(session: Session, run_id: int) -> Sequence[Elite]:
    get_run(session, run_id)
    return session.scalars(select(Elite).where(Elite.run_id == run_id)
                           .order_by(Elite.generation)).all()


def get_elite(session: Session, run_id: int, generation: int | None) -> Elite:
    get_run(session, run_id)
    query = select(Elite).where(Elite.run_id == run_id)
    if generation is None:
        query = query.order_by(Elite.generation.desc()).limit(1)
    else:
        query = query.where(Elite.generation == generation)
    elite = session.scalar(query)
    if elite is None and generation is None:  # the run exists; it has stored nothing yet
        raise NotReadyError(f"run {run_id} has no elite yet: no generation is stored",
                            field="generation")
    if elite is None:
        raise NotFoundError(f"run {run_id} has no elite for generation {generation}",
                            field="generation")
    return elite


def list_weight_stats(session: Session, run_id: int, generation: int | None
                      ) -> Sequence[WeightStat]:
    get_run(session, run_id)
    query = select(WeightStat).where(WeightStat.run_id == run_id)
    if generation is not None:
        query = query.where(or_(WeightStat.generation == generation,
                                WeightStat.kind == "direct_init"))
    return session.scalars(query.order_by(WeightStat.generation, WeightStat.kind,
                                          WeightStat.id)).all()


# -- replays ------------------------------------------------------------------------------

def elite_document(session: Session, run_id: int, generation: int | None) -> EliteDocument:
    """A run's elite of ``generation`` (default: the latest) as a downloadable document."""
    run = get_run(session, run_id)
    elite = get_elite(session, run_id, generation)
    return EliteDocument(config=stored_config(run), genome=elite.genome,
                         generation=elite.generation,
                         validation=RecordedEpisodes(seeds=elite.validation_seeds,
                                                     returns=elite.validation_returns),
                         numerics=elite.numerics, genome_size=run.genome_size,
                         policy_params=run.policy_params)


def create_replay(session: Session, body: ReplayCreate, settings: Settings) -> Replay:
    """Validate what to replay (an uploaded elite, or a run's) and queue it."""
    from worker.evolution.exceptions import GenomeFormatError

    if (body.elite is None) == (body.run_id is None):
        raise InvalidRequestError("elite: give either an elite document or a run_id",
                                  field="elite")
    if body.elite is not None:
        import json

        try:
            document = load_elite(json.dumps(body.elite))
        except GenomeFormatError as exc:
            raise InvalidRequestError(str(exc), field=str(exc).split(":", 1)[0]) from None
        run_id = None
    else:
        assert body.run_id is not None
        document = elite_document(session, body.run_id, body.generation)
        run_id = body.run_id
    recorded: list[float] | None = None
    if body.seeds is not None:
        seeds = list(body.seeds)
    else:
        seeds = list(document.validation.seeds)
        recorded = list(document.validation.returns)
    if body.episodes is not None:
        seeds = seeds[: body.episodes]
        recorded = recorded[: body.episodes] if recorded is not None else None
    if not seeds:
        raise InvalidRequestError("seeds: nothing to replay", field="seeds")
    if len(seeds) > settings.max_replay_episodes:
        raise LimitExceededError(f"episodes: at most {settings.max_replay_episodes} episodes "
                                 "on this server", field="episodes")
    replay = Replay(run_id=run_id, status="queued", document=document.model_dump(mode="json"),
                    seeds=seeds, recorded_returns=recorded)
    session.add(replay)
    session.commit()
    return replay


def get_replay(session: Session, replay_id: int) -> Replay:
    replay = session.get(Replay, replay_id)
    if replay is None:
        raise NotFoundError(f"replay {replay_id} does not exist", field="replay_id")
    return replay


def queued_replays(session: Session, older_than_s: float) -> list[int]:
    """Replays still waiting for a worker after ``older_than_s`` (the reconciler's to check)."""
    cutoff = datetime.now(UTC) - timedelta(seconds=older_than_s)
    return list(session.scalars(select(Replay.id).where(Replay.status == "queued",
                                                        Replay.created_at < cutoff)))


def start_replay(session: Session, replay_id: int) -> Replay | None:
    """Mark a queued replay running; None when it is not queued (a duplicate job)."""
    replay = get_replay(session, replay_id)
    if replay.status != "queued":
        return None
    replay.status = "running"
    session.commit()
    return replay


def finish_replay(session: Session, replay_id: int, *, returns: list[float] | None = None,
                  frames: int | None = None, error: str | None = None,
                  video: bytes | None = None, video_frames: int | None = None) -> Replay:
    replay = get_replay(session, replay_id)
    replay.status = "failed" if error is not None else "completed"
    replay.returns, replay.frames, replay.error = returns, frames, error
    replay.video, replay.video_frames = video, video_frames
    replay.finished_at = datetime.now(UTC)
    session.commit()
    return replay
