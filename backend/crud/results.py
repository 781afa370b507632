"""Generations, elites and weight statistics: stored when a phase is told (the queue's
``advance_run``), read by the API."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from sqlalchemy import func, or_, select
from sqlalchemy.orm import Session

from worker.evolution.elite_file import EliteDocument, RecordedEpisodes, embed
from worker.evolution.registry import method_label
from worker.evolution.reports import GenerationReport, TestReport

from ..exceptions import (
    InvalidRequestError,
    NotFoundError,
    NotReadyError,
)
from ..models import Elite, Generation, Run, WeightStat
from ..schemas import (
    GENERATION_FIELDS,
)
from ..status import RunStatus
from .checkpoints import run_checkpoints
from .runs import get_run, stored_config, transition


def add_generation(session: Session, run: Run, report: GenerationReport,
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
        algorithm_stats=report.algorithm_stats or None,
        evaluation_wall_s=report.evaluation_wall_s, validation_wall_s=report.validation_wall_s,
        decode_wall_s=report.decode_wall_s,
        selection={"elite_index": report.elite_index,
                   "candidates": [c.model_dump() for c in report.candidates]})
    session.add(generation)
    session.add(Elite(run_id=run.id, generation=report.generation, genome=report.elite,
                      validation_mean=report.elite_validation_mean,
                      validation_std=report.elite_validation_std,
                      validation_seeds=report.validation_seeds,
                      validation_returns=report.elite_validation_returns,
                      numerics=numerics or {},
                      observation_norm=report.observation_norm
                      and report.observation_norm.model_dump()))
    for kind, rows in (("policy", report.weight_stats), ("genome", report.genome_stats),
                       ("direct_init", report.direct_init_stats)):
        for stats in rows:
            session.add(WeightStat(run_id=run.id, generation=report.generation, kind=kind,
                                   name=stats.name, stats=stats.model_dump()))
    if run.status == RunStatus.QUEUED:
        transition(run, RunStatus.RUNNING)
    run.generations_done = report.generation + 1
    run.frames_total = report.frames_total
    run.last_score = report.elite_validation_mean
    run.best_score = max(run.best_score if run.best_score is not None else -math.inf,
                         report.elite_validation_mean)
    if report.done and run.status == RunStatus.RUNNING and run.config.get("test_episodes", 0) == 0:
        transition(run, RunStatus.COMPLETED)
    return generation


def add_test(run: Run, report: TestReport) -> None:
    run.test_score = report.test_mean
    run.test_returns = list(report.test_returns)
    run.frames_test = report.frames_test
    if run.status == RunStatus.RUNNING:
        transition(run, RunStatus.COMPLETED)




def _generation_dict(row: Mapping[str, Any], fields: Sequence[str]) -> dict[str, Any]:
    out = {name: row[name] for name in fields}
    if "fitness" in out:
        out["fitness"] = np.frombuffer(out["fitness"], dtype="<f8").tolist()
    return out


def list_generations(session: Session, run_id: int, *, since: int | None = None,
                     fields: Sequence[str] | None = None, max_points: int | None = None
                     ) -> tuple[list[dict[str, Any]], int, bool]:
    """Generations after ``since``, optionally only some fields, thinned to at most
    ``max_points`` rows without losing a spike: the generations fall into buckets of equal
    width, and each bucket keeps its generations with the lowest and the highest elite
    validation mean and its last (the first and last generations always stay). Thinning
    evenly (every k-th) could drop the generation where the elite jumped; W&B draws min/max
    buckets for the same reason (TensorBoard keeps a reservoir sample)."""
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
        first = session.scalar(select(func.min(Generation.index)).where(*where))
        query = query.where(Generation.index.in_(_bucket_extremes(where, first, total,
                                                                  max_points)))
    rows = session.execute(query.order_by(Generation.index)).mappings().all()
    return [_generation_dict(r, chosen) for r in rows], total, downsampled


ROWS_PER_BUCKET = 3  # its lowest and highest elite, and its last generation


def _bucket_extremes(where: list, first: int, total: int, max_points: int):
    """The indices a thinned page keeps (a subquery): per bucket of ``step`` consecutive
    generations the lowest and highest elite validation mean (the earliest on ties) and the
    bucket's last, plus the very first. ``step`` makes the buckets few enough that the rows
    kept never exceed ``max_points``."""
    buckets = max(1, (max_points - 1) // ROWS_PER_BUCKET)
    step = math.ceil(total / buckets)
    bucket = (Generation.index - first) // step
    score = Generation.elite_validation_mean
    ranked = select(
        Generation.index.label("index"),
        func.row_number().over(partition_by=bucket, order_by=(score.asc(), Generation.index)
                               ).label("low"),
        func.row_number().over(partition_by=bucket, order_by=(score.desc(), Generation.index)
                               ).label("high"),
        func.max(Generation.index).over(partition_by=bucket).label("end"),
    ).where(*where).subquery()
    return select(ranked.c.index).where(or_(ranked.c.low == 1, ranked.c.high == 1,
                                            ranked.c.index == ranked.c.end,
                                            ranked.c.index == first))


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




def elite_document(session: Session, run_id: int, generation: int | None) -> EliteDocument:
    """A run's elite of ``generation`` (default: the latest) as a downloadable document."""
    run = get_run(session, run_id)
    elite = get_elite(session, run_id, generation)
    base = elite.genome.get("base")  # an ES mean: the document carries the vector
    carried = run_checkpoints(session, run_id, {base} if base else set())
    return EliteDocument(config=stored_config(run), genome=elite.genome,
                         checkpoints=embed(carried),
                         generation=elite.generation,
                         validation=RecordedEpisodes(seeds=elite.validation_seeds,
                                                     returns=elite.validation_returns),
                         numerics=elite.numerics, genome_size=run.genome_size,
                         policy_params=run.policy_params,
                         observation_norm=elite.observation_norm)


def compared_runs(session: Session, run_ids: Sequence[int], groups: Sequence[str]
                  ) -> dict[str, list[Run]]:
    """The runs to compare by group: every run of each named group, then each listed run in
    its own group (or under its group's name)."""
    members: dict[str, list[Run]] = {}
    for group in groups:
        runs = session.scalars(select(Run).where(Run.group_name == group)
                               .order_by(Run.id)).all()
        if not runs:
            raise NotFoundError(f"groups: no runs in group {group!r}", field="groups")
        members[group] = list(runs)
    for run_id in run_ids:
        run = session.get(Run, run_id)
        if run is None:
            raise NotFoundError(f"runs: run {run_id} does not exist", field="runs")
        members.setdefault(run.group_name or f"run {run.id}", []).append(run)
    return members


def by_method(members: dict[str, list[Run]]) -> dict[str, list[Run]]:
    """The same runs regrouped by algorithm x encoding (``registry.method_label``), each run
    once, in the order of the method labels."""
    regrouped: dict[str, dict[int, Run]] = {}
    for runs in members.values():
        for run in runs:
            regrouped.setdefault(method_label(run.algorithm, run.encoding), {})[run.id] = run
    return {label: list(regrouped[label].values()) for label in sorted(regrouped)}


def without_repeats(members: dict[str, list[Run]]
                    ) -> tuple[dict[str, list[Run]], list[dict[str, Any]]]:
    """Each group's runs with one run per config, and the runs left out.

    A run is deterministic, so two runs of one config and seed (a clone, a resubmitted form)
    are the same sample twice: counted as two they would give a zero-width interval and a
    spurious test. Configs are compared as the engine reads them (``stored_config``), so a
    clone of a run stored before a field existed still matches it. The first run is kept."""
    kept: dict[str, list[Run]] = {}
    repeats: list[dict[str, Any]] = []
    for name, runs in members.items():
        first: dict[str, Run] = {}
        for run in runs:
            key = stored_config(run).model_dump_json()
            if key in first:
                repeats.append({"group": name, "run": run.id, "repeats": first[key].id})
            else:
                first[key] = run
        kept[name] = list(first.values())
    return kept, repeats


def elite_curve(session: Session, run_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(generation, frames, elite validation mean) of every stored generation, in order."""
    rows = session.execute(select(Generation.index, Generation.frames_total,
                                  Generation.elite_validation_mean)
                           .where(Generation.run_id == run_id)
                           .order_by(Generation.index)).all()
    return (np.array([r[0] for r in rows], dtype=np.int64),
            np.array([r[1] for r in rows], dtype=np.int64),
            np.array([r[2] for r in rows], dtype=np.float64))
