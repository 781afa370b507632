"""Sweeps: expand a request into points and their runs, estimate and cap its cost, store it,
admit its waiting runs as others end, pause, resume and cancel it as a whole.

A sweep's runs are ordinary runs (compare, replay and the statistics take them unchanged),
one group per point. They are made seed-major (every point's first seed, then every point's
second...), so a sweep shows a first score for every point before it adds seeds, and at most
``parallel`` of them play at once: the rest wait (status ``waiting``) and a worker's
reconciler admits the next as one ends (``admit_waiting``), so that a sweep beside other runs
takes the share of a few runs, not of all of its own (W&B's sweep agents and Optuna's
``n_jobs`` bound their trials the same way)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from worker.evolution.config import RunConfig, set_dotted

from .. import sweeping
from ..exceptions import (
    ConfigValidationError,
    InvalidRequestError,
    InvalidTransitionError,
    LimitExceededError,
    NotFoundError,
)
from ..models import Run, Sweep, utcnow
from ..schemas import NAME_MAX, SweepCreate, SweepEstimate
from ..settings import Settings
from ..status import ACTIVE, FINISHED, RunStatus
from .runs import Admit, check_limits, new_run, resolve_config, transition
from .sweep_costs import check_caps, sweep_estimate


def _remapped(exc: ConfigValidationError, body: SweepCreate, values: dict[str, Any]
              ) -> ConfigValidationError:
    """A point's config errors at the swept field that caused them (``fields.1.values``,
    or ``fields.1.field`` for a field the config does not have), with the point's value."""
    errors = []
    for e in exc.errors:
        found = dict(e)
        for i, f in enumerate(body.fields):
            dotted = f"config.{f.field}"
            if e["field"] == dotted or e["field"].startswith(dotted + "."):
                part = "field" if e["type"] == "extra_forbidden" else "values"
                found["field"] = f"fields.{i}.{part}"
                found["message"] = f"{f.field}={values[f.field]!r}: {e['message']}"
        errors.append(found)
    return ConfigValidationError(errors)


def point_configs(body: SweepCreate, settings: Settings
                  ) -> tuple[list[dict[str, Any]], list[RunConfig]]:
    """The sweep's points and each point's config (seed as the base gives it), checked as a
    run's would be; errors name the request field."""
    count = sweeping.point_count(body.fields, body.mode, body.samples)
    if count * body.seeds > settings.max_sweep_runs:
        raise LimitExceededError(
            f"{count} points × {body.seeds} seeds make {count * body.seeds} runs; at most "
            f"{settings.max_sweep_runs} on this server", field="fields")
    points = sweeping.expand(body.fields, body.mode, body.samples, body.sweep_seed)
    configs = []
    for values in points:
        overrides = copy.deepcopy(body.config or {})
        for key in ("max_frames", "max_generations"):
            if getattr(body, key) is not None:
                overrides[key] = getattr(body, key)
        for i, (key, value) in enumerate(values.items()):
            try:
                set_dotted(overrides, key, value)
            except ValueError as exc:
                raise InvalidRequestError(str(exc), field=f"fields.{i}.field") from None
        try:
            config = resolve_config(body.preset, overrides)
        except ConfigValidationError as exc:
            raise _remapped(exc, body, values) from None
        check_limits(config, settings, 1)
        configs.append(config)
    return points, configs


def _admit_profiles(configs: Sequence[RunConfig], admit: Admit | None) -> None:
    if admit is not None:
        for numerics in sorted({c.numerics for c in configs}):
            admit(numerics, "config.numerics")


def check_sweep(session: Session, body: SweepCreate, settings: Settings, workers: int,
                admit: Admit | None = None) -> tuple[list[dict[str, Any]], SweepEstimate]:
    """What ``create_sweep`` would make of this body (the same checks), storing nothing."""
    points, configs = point_configs(body, settings)
    _admit_profiles(configs, admit)
    cost = sweep_estimate(session, configs, body.seeds, body.parallel, workers)
    check_caps(body, cost)
    return points, cost


def group_name(sweep_id: int | None, index: int, values: dict[str, Any]) -> str:
    """A point's group: ``sweep 3 #0: sigma=0.02 truncation=3`` (a check, before the sweep
    has an id: ``sweep (new) #0: ...``)."""
    named = "(new)" if sweep_id is None else sweep_id
    return f"sweep {named} #{index}: {sweeping.point_label(values)}"[:NAME_MAX]


def create_sweep(session: Session, body: SweepCreate, settings: Settings, workers: int,
                 admit: Admit | None = None) -> tuple[Sweep, list[Run]]:
    """The sweep and all its runs, stored; returns it and the runs queued now (the first
    ``parallel``), which the caller enqueues. The rest wait their turn."""
    points, configs = point_configs(body, settings)
    _admit_profiles(configs, admit)
    cost = sweep_estimate(session, configs, body.seeds, body.parallel, workers)
    check_caps(body, cost)
    first = configs[0]
    sweep = Sweep(name=body.name or f"{first.algorithm}-{first.encoding}-{first.env.id} sweep",
                  spec=body.model_dump(mode="json"), points=[], seeds=body.seeds,
                  parallel=body.parallel, estimate=cost.model_dump(mode="json"))
    session.add(sweep)
    session.flush()
    sweep.points = [{"index": i, "values": values, "group": group_name(sweep.id, i, values)}
                    for i, values in enumerate(points)]
    runs: list[Run] = []
    for k in range(body.seeds):
        for point, config in zip(sweep.points, configs, strict=True):
            seeded = config if k == 0 else config.with_overrides({"seed": config.seed + k})
            run = new_run(seeded, f"{point['group']} (seed {seeded.seed})"[:NAME_MAX],
                          point["group"], list(body.tags), body.notes)
            run.sweep_id, run.sweep_point = sweep.id, point["index"]
            if len(runs) >= body.parallel:
                run.status = RunStatus.WAITING
            runs.append(run)
    session.add_all(runs)
    session.commit()
    return sweep, [r for r in runs if r.status == RunStatus.QUEUED]


def get_sweep(session: Session, sweep_id: int) -> Sweep:
    sweep = session.get(Sweep, sweep_id)
    if sweep is None:
        raise NotFoundError(f"sweep {sweep_id} does not exist", field="sweep_id")
    return sweep


def sweep_runs(session: Session, sweep_id: int) -> Sequence[Run]:
    return session.scalars(select(Run).where(Run.sweep_id == sweep_id).order_by(Run.id)).all()


def status_counts(session: Session, sweep_ids: Sequence[int]) -> dict[int, dict[str, int]]:
    rows = session.execute(select(Run.sweep_id, Run.status, func.count())
                           .where(Run.sweep_id.in_(list(sweep_ids)))
                           .group_by(Run.sweep_id, Run.status)).all()
    counts: dict[int, dict[str, int]] = {i: {} for i in sweep_ids}
    for sweep_id, status, n in rows:
        counts[sweep_id][status] = int(n)
    return counts


def sweep_status(sweep: Sweep, counts: dict[str, int]) -> str:
    if sweep.cancelled_at is not None:
        return "cancelled"
    if all(RunStatus(s) in FINISHED for s in counts):
        return "completed"
    return "paused" if sweep.paused else "running"


def list_sweeps(session: Session, limit: int, offset: int) -> tuple[Sequence[Sweep], int]:
    total = int(session.scalar(select(func.count()).select_from(Sweep)) or 0)
    items = session.scalars(select(Sweep).order_by(Sweep.id.desc()).limit(limit)
                            .offset(offset)).all()
    return items, total


def _locked(session: Session, sweep_id: int) -> Sweep:
    """The sweep, its row written first: Postgres locks it to the commit and SQLite takes its
    one write lock, so two admissions (or an admission and a cancel) never interleave."""
    session.execute(update(Sweep).where(Sweep.id == sweep_id).values(admitted_at=utcnow()))
    return get_sweep(session, sweep_id)


def cancel_sweep(session: Session, sweep_id: int) -> tuple[Sweep, list[Run]]:
    """Cancel the sweep and every run of it not finished; returns those runs (their jobs are
    the caller's to drop). A cancelled sweep admits nothing more."""
    sweep = _locked(session, sweep_id)
    if sweep.cancelled_at is not None:
        raise InvalidTransitionError(f"sweep {sweep_id} is cancelled already", field="sweep_id")
    sweep.cancelled_at = utcnow()
    cancelled = [run for run in sweep_runs(session, sweep_id)
                 if RunStatus(run.status) not in FINISHED]
    for run in cancelled:
        transition(run, RunStatus.CANCELLED)
    session.commit()
    return sweep, cancelled


def pause_sweep(session: Session, sweep_id: int) -> tuple[Sweep, list[Run]]:
    """Admit nothing more until resumed; returns the sweep's runs playing now, which the
    caller asks to pause (each after its generation in progress, as a run's pause does)."""
    sweep = _locked(session, sweep_id)
    if sweep.cancelled_at is not None:
        raise InvalidTransitionError(f"sweep {sweep_id} is cancelled", field="sweep_id")
    sweep.paused = True
    session.commit()
    return sweep, [r for r in sweep_runs(session, sweep_id) if RunStatus(r.status) in ACTIVE]


def resume_sweep(session: Session, sweep_id: int) -> tuple[Sweep, list[Run]]:
    """Admit again; returns the sweep's paused runs, which the caller resumes."""
    sweep = _locked(session, sweep_id)
    if sweep.cancelled_at is not None:
        raise InvalidTransitionError(f"sweep {sweep_id} is cancelled", field="sweep_id")
    sweep.paused = False
    session.commit()
    return sweep, [r for r in sweep_runs(session, sweep_id) if r.status == RunStatus.PAUSED]


def admit_waiting(session: Session) -> list[int]:
    """Move each running sweep's next waiting runs to queued while fewer than its
    ``parallel`` are queued or running; returns their ids (the reconciler enqueues their
    starts, as for any queued run). Idempotent, and safe in several processes at once."""
    candidates = session.scalars(
        select(Sweep.id).where(Sweep.cancelled_at.is_(None), Sweep.paused.is_(False),
                               Sweep.id.in_(select(Run.sweep_id).where(
                                   Run.status == RunStatus.WAITING)))).all()
    admitted: list[int] = []
    for sweep_id in candidates:
        sweep = _locked(session, sweep_id)
        playing = int(session.scalar(select(func.count()).select_from(Run).where(
            Run.sweep_id == sweep_id, Run.status.in_(list(ACTIVE)))) or 0)
        free = sweep.parallel - playing
        if free > 0:
            for run in session.scalars(select(Run).where(
                    Run.sweep_id == sweep_id, Run.status == RunStatus.WAITING)
                    .order_by(Run.id).limit(free)):
                transition(run, RunStatus.QUEUED)
                admitted.append(run.id)
        session.commit()
    return admitted
