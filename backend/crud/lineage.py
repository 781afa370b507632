"""An elite's lineage and a generation's family tree, read from a run's stored generations
and retraced by the engine (worker/evolution/lineage.py, torch-free)."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from worker.evolution.exceptions import LineageError
from worker.evolution.genome import Genome
from worker.evolution.lineage import Ancestor, ancestry, family

from ..exceptions import NotFoundError, NotReadyError
from ..models import Elite, Generation, Run
from .results import get_elite
from .runs import get_run, stored_config


class _Stored:
    """A run's fitness arrays and selections, read once, in one query."""

    def __init__(self, session: Session, run_id: int) -> None:
        rows = session.execute(select(Generation.index, Generation.fitness,
                                      Generation.selection)
                               .where(Generation.run_id == run_id)).all()
        self.fitness = {i: np.frombuffer(f, dtype="<f8").tolist() for i, f, _ in rows}
        self.selection = {i: s for i, _, s in rows}

    def fitness_of(self, generation: int) -> list[float]:
        if generation not in self.fitness:
            raise NotReadyError(f"generation {generation} is not stored", field="generation")
        return self.fitness[generation]


def _ga_run(session: Session, run_id: int) -> Run:
    run = get_run(session, run_id)
    if run.algorithm != "ga":
        raise NotReadyError(
            f"run {run_id} is {run.algorithm}, not the Deep GA: its elites are not grown by "
            "appended mutations, so they have no lineage to draw", field="run_id")
    return run


def _walk(session: Session, run: Run, generation: int | None
          ) -> tuple[Elite, _Stored, list[Ancestor]]:
    elite = get_elite(session, run.id, generation)
    config = stored_config(run)
    stored = _Stored(session, run.id)
    scores = dict(session.execute(select(Elite.generation, Elite.validation_mean)
                                  .where(Elite.run_id == run.id)).all())
    try:
        steps = ancestry(config.seed, config.truncation, config.validation_split[0],
                                 Genome.from_dict(elite.genome), elite.generation,
                                 stored.fitness_of, stored.selection.get, scores)
    except LineageError as exc:
        raise NotReadyError(f"run {run.id}: {exc}", field="run_id") from None
    return elite, stored, steps


def _ancestor(a: Ancestor) -> dict[str, Any]:
    found = asdict(a)
    found["mutation"] = None if a.mutation is None else {
        "seed": a.mutation.seed, "seed_text": str(a.mutation.seed), "sigma": a.mutation.sigma,
        "target": a.mutation.target}
    return found


def elite_lineage(session: Session, run_id: int, generation: int | None) -> dict[str, Any]:
    """The elite of ``generation`` (default: the latest) and its ancestor in every
    generation, oldest first, checked against its seed list."""
    run = _ga_run(session, run_id)
    elite, stored, steps = _walk(session, run, generation)
    old = sorted(g for g, s in stored.selection.items() if s is None and g <= elite.generation)
    return {"run_id": run_id, "generation": elite.generation, "genome": elite.genome,
            "mutations": len(elite.genome.get("mutations", [])),
            "steps": [_ancestor(a) for a in steps],
            "selection_stored": not old,
            "note": None if not old else (
                f"{len(old)} generation(s) were stored before their selection was kept: their "
                "ancestors show a validation score only where they were that generation's "
                "elite, and whether they were is known only where the walk shows it")}


def generation_family(session: Session, run_id: int, generation: int,
                      elite_generation: int | None) -> dict[str, Any]:
    """Generation ``generation`` as children of the one before, with the line of the elite
    of ``elite_generation`` (default: the latest) through them."""
    run = _ga_run(session, run_id)
    config = stored_config(run)
    elite, stored, steps = _walk(session, run, elite_generation)
    if generation > elite.generation:
        raise NotFoundError(f"generation {generation} is after the elite's "
                            f"({elite.generation})", field="generation")
    try:
        tree = family(config.seed, config.truncation, generation,
                              stored.fitness_of(generation - 1) if generation else [],
                              stored.fitness_of(generation))
    except LineageError as exc:
        raise NotReadyError(str(exc), field="generation") from None
    at = {a.generation: a.index for a in steps}
    return {**tree, "run_id": run_id, "elite_generation": elite.generation,
            "line": {"parent": at[generation - 1], "child": at[generation]}}
