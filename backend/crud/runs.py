"""Runs: create (from a preset and overrides, as a new run stores its config), check, read,
list, edit, delete and their status changes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from typing import Any, NamedTuple, get_args

from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.orm import Session, defer, load_only

from worker.evolution.config import RunConfig, config_errors, deep_merge
from worker.evolution.presets import PRESETS
from worker.evolution.sizes import chunk_space, parameter_counts, size_warnings

from ..exceptions import (
    ConfigValidationError,
    InvalidRequestError,
    InvalidTransitionError,
    LimitExceededError,
    NotFoundError,
)
from ..models import Run
from ..schemas import RunCheckPublic, RunCreate, RunSortKey, RunUpdate
from ..settings import Settings
from ..status import FINISHED, RunStatus, check_transition
from .costs import cost_estimate

# Called with a run's numerics and the request field that chose it, before anything is
# stored: raises where no worker could play that profile (``backend.queue.require_workers``).
Admit = Callable[[str, str], None]

SORTABLE: dict[RunSortKey, Any] = {
    "id": Run.id, "created_at": Run.created_at, "name": Run.name, "best_score": Run.best_score,
    "frames_total": Run.frames_total, "status": Run.status, "env": Run.env_id}
assert set(SORTABLE) == set(get_args(RunSortKey)), "every sort key the API takes has a column"


def resolve_config(preset: str | None, overrides: dict[str, Any] | None) -> RunConfig:
    """A preset (or the defaults) with overrides merged in, as a new run stores it (every
    'unset: auto' field given its value); pydantic errors name the field."""
    if preset is not None and preset not in PRESETS:
        raise InvalidRequestError(f"preset: unknown preset {preset!r} (known: "
                                  f"{', '.join(PRESETS)})", field="preset")
    base = PRESETS[preset].config.model_dump() if preset else RunConfig().model_dump()
    try:
        return RunConfig.model_validate(deep_merge(base, overrides or {})).resolved()
    except ValidationError as exc:
        raise ConfigValidationError([{**e, "field": f"config.{e['field']}".rstrip(".")}
                                     for e in config_errors(exc)]) from None


def check_limits(config: RunConfig, settings: Settings, repeats: int) -> None:
    if config.population_size > settings.max_population:
        raise LimitExceededError(f"config.population_size: at most {settings.max_population} "
                                 "on this server", field="config.population_size")
    if config.max_generations > settings.max_generations:
        raise LimitExceededError(f"config.max_generations: at most {settings.max_generations} "
                                 "on this server", field="config.max_generations")
    if repeats > settings.max_repeats:
        raise LimitExceededError(f"repeats: at most {settings.max_repeats} on this server",
                                 field="repeats")


def new_run(config: RunConfig, name: str, group: str | None, tags: list[str],
             notes: str) -> Run:
    genome_size, policy_params = parameter_counts(config)
    return Run(name=name, status=RunStatus.QUEUED, algorithm=config.algorithm,
               encoding=config.encoding, env_id=config.env.id,
               config=config.model_dump(mode="json"), seed=config.seed, group_name=group,
               tags=tags, notes=notes, generations_done=0, frames_total=0,
               genome_size=genome_size, policy_params=policy_params)


def check_run(session: Session, body: RunCreate, settings: Settings, workers: int,
              admit: Admit) -> RunCheckPublic:
    """What ``create_runs`` would make of this body (the same checks), without storing."""
    config = resolve_config(body.preset, body.config)
    check_limits(config, settings, body.repeats)
    admit(config.numerics, "config.numerics")
    genome_size, policy_params = parameter_counts(config)
    cost = cost_estimate(session, config, workers, repeats=body.repeats)
    return RunCheckPublic(config=config, runs=body.repeats, genome_size=genome_size,
                          policy_params=policy_params, compression=policy_params / genome_size,
                          chunk_space=chunk_space(config), estimate=cost,
                          warnings=size_warnings(config.encoding, genome_size, policy_params)
                          + cost.warnings)


def create_runs(session: Session, body: RunCreate, settings: Settings,
                admit: Admit | None = None) -> list[Run]:
    """The body's runs, stored queued; ``admit`` refuses a profile no worker can play (None:
    no such check, for callers that store runs to play them directly, as the tests do)."""
    config = resolve_config(body.preset, body.config)
    check_limits(config, settings, body.repeats)
    if admit is not None:
        admit(config.numerics, "config.numerics")
    name = body.name or f"{config.algorithm}-{config.encoding}-{config.env.id}"
    group = body.group
    if body.repeats > 1 and group is None:
        group = f"{name}-x{body.repeats}"
    runs = []
    for k in range(body.repeats):
        seeded = config if k == 0 else config.with_overrides({"seed": config.seed + k})
        label = name if body.repeats == 1 else f"{name} (seed {seeded.seed})"
        runs.append(new_run(seeded, label, group, list(body.tags), body.notes))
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
    """The run, its state left unread until asked for: the largest column by far (a
    10,000-genome state: its JSON parsed for each poll of GET /runs/{id} was a sixth of a busy
    API's samples), which the API never sends."""
    run = session.get(Run, run_id, options=[defer(Run.state)])
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    return run


class RunPhase(NamedTuple):
    """Where a run stands, without its state: what a worker checks before it parses one."""

    status: str
    created_at: datetime
    generation: int | None  # None: no state yet (the run has not started)
    phase: str | None


def run_phase(session: Session, run_id: int) -> RunPhase:
    """The run's status, creation time and the generation and phase of its state, from the
    columns kept beside it: the state itself (a whole population's seed lists, which grow
    with every generation) is neither read, sent nor parsed."""
    row = session.execute(select(
        Run.status, Run.created_at, Run.state_generation, Run.state_phase).where(
        Run.id == run_id)).one_or_none()
    if row is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    return RunPhase(*row)


def run_status(session: Session, run_id: int) -> str | None:
    """The run's status alone (None if it was deleted): a poll that never loads the state."""
    return session.scalar(select(Run.status).where(Run.id == run_id))


def list_runs(session: Session, *, status: str | None = None, env: str | None = None,
              algorithm: str | None = None, encoding: str | None = None,
              group: str | None = None, tag: str | None = None, q: str | None = None,
              archived: bool | None = False, sort: str = "id", order: str = "desc",
              limit: int = 50, offset: int = 0) -> tuple[Sequence[Run], int]:
    """A page of runs; ``archived``: False hides archived runs (the default view), True
    lists only them, None both."""
    query = select(Run)
    if archived is not None:
        query = query.where(Run.archived.is_(archived))
    # Searches by part of the text, in any case: a name, or an env ("frostbite" finds
    # ALE/Frostbite-v5). LIKE's own wildcards in the text are matched as themselves.
    for column, text in ((Run.name, q), (Run.env_id, env)):
        if text:
            escaped = text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
            query = query.where(func.lower(column).like(f"%{escaped.lower()}%", escape="\\"))
    for column, value in ((Run.status, status),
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


def transition(run: Run, target: RunStatus) -> None:
    """Move a run to ``target`` if the state machine allows it (else InvalidTransitionError),
    stamping when it started or finished: the one place a status is written."""
    run.status = check_transition(run.status, target)
    now = datetime.now(UTC)
    if target == RunStatus.RUNNING and run.started_at is None:
        run.started_at = now
    if target in FINISHED:
        run.finished_at = now


def set_status(session: Session, run_id: int, target: RunStatus,
               error: str | None = None) -> Run:
    run = get_run(session, run_id)
    transition(run, target)
    if error is not None:
        run.error = error
    session.commit()
    return run


def clone_run(session: Session, run_id: int, admit: Admit) -> Run:
    source = get_run(session, run_id)
    config = stored_config(source)
    admit(config.numerics, "run_id")
    clone = new_run(config, f"{source.name} (clone)", source.group_name, list(source.tags),
                     source.notes)
    clone.repeat_of = source.repeat_of or source.id
    session.add(clone)
    session.commit()
    return clone
