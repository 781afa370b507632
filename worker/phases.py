"""A run's current phase, parsed once per worker process.

A run's state holds its whole population's seed lists, which grow by a mutation a genome every
generation. At a few hundred generations (MinAtar Breakout's short episodes at 2M steps),
loading and validating it took more of a worker's time than playing the episodes: py-spy on a
study's worker found the state's JSON and ``Genome.from_dict`` in ~40% of its samples, the
reconciler's share ~16%, the evaluation ~34%. So a worker first asks the database where a run
stands (``crud.run_phase``: the generation and phase read out of the state's JSON) and loads
and parses a state only the first time it meets that phase; the chunk jobs, the gather and the
reconciler's ``enqueue_phase`` share the parsed copy. A run (its id and creation time) with a
generation and phase names one state only (the run is deterministic and its config cannot
change), so a kept copy is never out of date.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

from backend import crud
from backend.crud.runs import RunPhase
from worker.context import PHASES_KEPT, ParsedPhase, WorkerContext
from worker.evolution.algorithms import build_algorithm
from worker.evolution.ask_tell import AlgorithmState
from worker.evolution.config import RunConfig


def parsed_phase(ctx: WorkerContext, run_id: int, at: RunPhase) -> ParsedPhase | None:
    """The phase ``at`` names, parsed once and kept; None when the run moved past it between
    ``at`` was read and its state was. Raises NotFoundError if the run was deleted."""
    # created_at tells apart a new run that reuses a deleted run's id (SQLite may reuse it).
    key = (run_id, at.created_at.isoformat(), at.generation, at.phase)
    cached = ctx.phases.get(key)
    if cached is not None:
        return cached
    with without_gc(), ctx.sessions() as session:
        run = crud.get_run(session, run_id)
        state_data, config_data = run.state, run.config
    if state_data is None or (state_data["generation"], state_data["phase"]) != (
            at.generation, at.phase):
        return None
    config = RunConfig.from_stored(config_data)
    algorithm = build_algorithm(config, checkpoints=ctx.stored_checkpoints(run_id))
    with without_gc():
        state = algorithm.load_state(state_data)
    return _keep(ctx, run_id, ParsedPhase(config, algorithm, state, None, key[1]))


@contextmanager
def without_gc() -> Iterator[None]:
    """No garbage collection while a state is read or written: its tens of thousands of new
    lists and entries hold no cycles, yet each allocation burst set off collections that walk
    a worker's whole heap (a 1.8 MB state's JSON: 46 ms to decode without, 79-83 ms with, in a
    process holding 300k other small lists). What cycles there are wait for the next one."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def keep_next(ctx: WorkerContext, run_id: int, told: ParsedPhase, state: AlgorithmState
              ) -> None:
    """Keep the state a gather just stored as the run's next phase, parsed: this worker
    need not read back what it wrote (its ``enqueue_phase`` and next chunk jobs use it)."""
    if not state.done:
        _keep(ctx, run_id, told._replace(state=state))


def _keep(ctx: WorkerContext, run_id: int, phase: ParsedPhase) -> ParsedPhase:
    phase = phase._replace(task=phase.algorithm.ask(phase.state))
    ctx.phases[(run_id, phase.created, phase.state.generation, phase.state.phase.value)] = phase
    while len(ctx.phases) > PHASES_KEPT:
        ctx.phases.popitem(last=False)
    return phase
