"""The RQ job functions: the one adapter between the engine, the queue and the database.

A run moves phase by phase (evaluate, then validate, per generation). For each phase the
population is cut into chunks; each chunk is a job any worker may take (``evaluate_chunk``),
and a job that depends on all of them (``gather``) tells the algorithm, stores the phase's
outcome and the new state in one transaction, then enqueues the next phase.

The database is the source of truth and Redis is disposable. Every chunk's result is stored
once, keyed by (run, generation, phase, chunk); every job first checks that the run is still in
its phase and drops itself otherwise; ``reconcile`` re-enqueues whatever a run's current phase
is missing (lost jobs, an emptied Redis, a killed worker's chunk). Because every piece of work
is deterministic, a retried chunk gives the same numbers, so the end result is the same.
"""

from __future__ import annotations

import functools
import threading
import traceback
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from redis import Redis
from rq import Queue, Worker
from rq.job import Job, JobStatus
from rq.worker_registration import clean_worker_registry
from sqlalchemy.orm import Session, sessionmaker

from backend import crud
from backend.db import make_engine, session_factory
from backend.exceptions import NotFoundError
from backend.queue import (
    QUEUE_NAME,
    REPLAY_TASK,
    START_TASK,
    alive_key,
    replay_job_id,
    run_job_prefix,
    taken_key,
)
from backend.settings import Settings, get_settings
from backend.status import RunStatus
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import EvaluationResult, Evaluator
from worker.evolution.exceptions import EvaluationInterrupted
from worker.evolution.ga import DeepGA, EvaluationTask, GAState
from worker.evolution.loop import initial_state, with_diagnostics
from worker.evolution.reports import GenerationReport, TestReport
from worker.numerics import numerics_profile

CHUNK_TASK = "worker.tasks.evaluate_chunk"
GATHER_TASK = "worker.tasks.gather"
JOB_TIMEOUT_S = 24 * 3600  # Atari chunks can take long; lost ones are found by heartbeats
RESULT_TTL_S = 600
FAILURE_TTL_S = 7 * 24 * 3600  # a failed job's traceback stays on the queue page a week
EVALUATORS_KEPT = 8  # evaluation setups whose envs and decode caches a worker keeps warm
CACHE_BYTES = 256 * 1024 * 1024  # each one's decode cache: ~38 Nature-DQN parents
PHASES_KEPT = 64  # parsed phases (state + task) a worker keeps, for runs that interleave
# The config fields an Evaluator depends on (worker/evolution/evaluation.py): all else (seed,
# population, sigma, budgets) changes which genomes and seeds it is given, never how it plays.
EVALUATION_FIELDS = {"env", "policy", "encoding", "hyper", "eval_slots", "device"}
WAITING = {JobStatus.DEFERRED, JobStatus.SCHEDULED}  # released by RQ, not taken by a worker
# A worker takes a job by moving it from the queue to RQ's intermediate list, then marks it
# started (milliseconds later). One killed in between leaves it "queued" in no queue at all,
# which RQ's own clean-up fails only after 11 minutes: judged lost after this grace instead.
TAKEN_GRACE_S = 2.0
TAKEN_MARK_MS = 600_000  # how long that first sighting is remembered
ACTIVE = (RunStatus.QUEUED, RunStatus.RUNNING)
REPLAY_GRACE_S = 5  # a replay queued this long without a live job was lost with Redis


class ParsedPhase(NamedTuple):
    """One phase of one run, parsed: what its chunk jobs and its gather work from."""

    config: RunConfig
    algorithm: DeepGA
    state: GAState
    task: EvaluationTask


@dataclass
class WorkerContext:
    """What a worker process holds between jobs: connections and warm evaluators."""

    settings: Settings
    connection: Redis
    sessions: sessionmaker[Session]
    name: str = "local"
    evaluators: OrderedDict[str, Evaluator] = field(default_factory=OrderedDict)
    phases: OrderedDict[tuple[int, str, int, str], ParsedPhase] = field(
        default_factory=OrderedDict)
    # Set on SIGTERM: the chunk in progress stops within tenths of a second, unstored, and is
    # run again later by whichever worker takes it (as after a kill), so stopping is quick.
    stopping: threading.Event = field(default_factory=threading.Event)

    @property
    def queue(self) -> Queue:
        return Queue(QUEUE_NAME, connection=self.connection)

    def evaluator(self, config: RunConfig) -> Evaluator:
        """A warm evaluator for this config, shared by every run that evaluates the same way.

        Keyed by what evaluation depends on (env, policy, encoding, slots, device), not the
        whole config: runs that differ only in seed, population or sigma (a study's seeds and
        methods, interleaved on the queue) reuse one set of envs and one decode cache. Sharing
        the cache is safe: a decoded genome depends only on its seed list and the encoding."""
        key = config.model_dump_json(include=EVALUATION_FIELDS)
        evaluator = self.evaluators.get(key)
        if evaluator is None:
            evaluator = self.evaluators[key] = Evaluator(config, cache_bytes=CACHE_BYTES)
            while len(self.evaluators) > EVALUATORS_KEPT:
                self.evaluators.popitem(last=False)[1].close()
        self.evaluators.move_to_end(key)
        return evaluator


_context: WorkerContext | None = None


def configure(settings: Settings, connection: Redis, name: str = "local") -> WorkerContext:
    """Set this process's context (``hne worker`` does, before it takes jobs)."""
    global _context
    _context = WorkerContext(settings, connection,
                             session_factory(make_engine(settings.resolved_database_url)), name)
    return _context


def context() -> WorkerContext:
    if _context is None:  # a plain `rq worker`: settings from the environment
        settings = get_settings()
        if not settings.redis_url:
            raise RuntimeError("REDIS_URL is not set")
        return configure(settings, Redis.from_url(settings.redis_url))
    return _context


def job_id(run_id: int, generation: int, phase: str, part: str) -> str:
    return f"{run_job_prefix(run_id)}{generation}-{phase}-{part}"


# -- jobs ---------------------------------------------------------------------------------

INFRASTRUCTURE = ("redis.", "rq.", "sqlalchemy.", "psycopg")


def _is_infrastructure(error: BaseException) -> bool:
    """Redis, the queue or the database failing: the job fails and is retried, the run lives."""
    return type(error).__module__.startswith(INFRASTRUCTURE)


def _marks_run_failed(job: Callable[..., str]) -> Callable[..., str]:
    """A job whose *work* raises marks its run failed, with the traceback. A failure of Redis
    or the database only fails the job: the reconciler enqueues the work again."""

    @functools.wraps(job)
    def wrapper(run_id: int, *args: Any) -> str:
        try:
            return job(run_id, *args)
        except Exception as error:
            if not _is_infrastructure(error):
                _fail(context(), run_id, f"{job.__name__}{(run_id, *args)}")
            raise

    return wrapper


@_marks_run_failed
def start_run(run_id: int) -> str:
    """Give a queued run its initial state, then enqueue its current phase."""
    ctx = context()
    with ctx.sessions() as session:
        run = crud.get_run(session, run_id)
        if run.status not in ACTIVE:
            return f"skipped: run {run_id} is {run.status}"
        if run.state is None:
            config = RunConfig.from_stored(run.config)
            state, probed = initial_state(ctx.evaluator(config), config)
            crud.init_state(session, run_id, state.model_dump(mode="json"),
                            initial_policies=probed.model_dump(mode="json"))
        else:
            crud.init_state(session, run_id, run.state)
    return enqueue_phase(run_id)


@_marks_run_failed
def evaluate_chunk(run_id: int, generation: int, phase: str, chunk: int) -> str:
    ctx = context()
    loaded = _current(ctx, run_id, generation, phase)
    if isinstance(loaded, str):
        return loaded
    config = loaded.config
    part = loaded.task.chunks(config.chunk_size_for(phase))[chunk]
    try:
        result = ctx.evaluator(config).evaluate(
            part.genomes, part.seeds,
            should_stop=lambda: ctx.stopping.is_set() or _stopped(ctx, run_id))
    except EvaluationInterrupted:
        if ctx.stopping.is_set():
            return "interrupted: the worker is stopping (the chunk runs again elsewhere)"
        return f"interrupted: run {run_id} is no longer active"
    with ctx.sessions() as session:
        stored = crud.store_chunk(session, run_id, generation, phase, chunk,
                                  returns=result.returns, lengths=result.lengths,
                                  frames=result.frames, steps=result.steps,
                                  wall_s=result.wall_s, decode_s=result.decode_s,
                                  worker=ctx.name)
    return "stored" if stored else "duplicate dropped"


@_marks_run_failed
def gather(run_id: int, generation: int, phase: str) -> str:
    ctx = context()
    loaded = _current(ctx, run_id, generation, phase)
    if isinstance(loaded, str):
        return loaded
    config, algorithm, state, task = loaded
    n_chunks = len(task.chunks(config.chunk_size_for(phase)))
    with ctx.sessions() as session:
        chunks = crud.stored_chunks(session, run_id, generation, phase)
    if len(chunks) < n_chunks:
        return f"waiting: {n_chunks - len(chunks)} chunk(s) missing (the reconciler re-runs them)"
    result = EvaluationResult.concat([
        EvaluationResult(returns=c.returns, frames=c.frames, steps=c.steps, wall_s=c.wall_s,
                         decode_s=c.decode_s, lengths=c.lengths)
        for c in (chunks[k] for k in range(n_chunks))])
    new_state, _, advanced = tell_and_store(ctx.sessions, ctx.evaluator(config), run_id,
                                            algorithm, state, task, result)
    if not advanced:
        return "duplicate dropped"
    if new_state.done:
        return "done"
    try:
        return enqueue_phase(run_id)
    except Exception as error:  # stored already; a lost Redis must not undo that
        if not _is_infrastructure(error):
            raise
        return f"advanced; the reconciler enqueues the next phase ({type(error).__name__})"


def tell_and_store(sessions: sessionmaker[Session], evaluator: Evaluator, run_id: int,
                   algorithm: DeepGA, state: GAState, task: EvaluationTask,
                   result: EvaluationResult
                   ) -> tuple[GAState, GenerationReport | TestReport | None, bool]:
    """Tell the algorithm a phase's result and store the outcome in one transaction.

    The one path by which generations reach the database: the gather job takes it, and so
    do the tests' factories, so that a test of stored results says something about
    production. The new state, the phase's report, and False when the run had moved past
    that phase (a duplicate gather: nothing stored)."""
    new_state, report = algorithm.tell(state, task, result)
    if isinstance(report, GenerationReport):
        report = with_diagnostics(evaluator, report)
    with sessions() as session:
        advanced = crud.advance_run(session, run_id, state.generation, state.phase.value,
                                    new_state.model_dump(mode="json"), report,
                                    numerics_profile())
    return new_state, report, advanced


def replay(replay_id: int) -> str:
    """Play a replay (returns and a GIF of its first episode); stored on the replay row."""
    from worker.replaying import execute_replay

    return execute_replay(context().sessions, replay_id)


def _current(ctx: WorkerContext, run_id: int, generation: int, phase: str
             ) -> ParsedPhase | str:
    """The run's config, algorithm, state and task, if it is still active and in this phase.

    The parsed phase is kept per worker: every chunk job of a phase would otherwise validate
    the whole population's state and rebuild its task again. A run (its id and creation time)
    with a generation and phase names one state only (the run is deterministic, its config
    cannot change), so the cached copy can never be out of date."""
    with ctx.sessions() as session:
        try:
            run = crud.get_run(session, run_id)
        except NotFoundError:
            return f"skipped: run {run_id} was deleted"
        if run.status not in ACTIVE:
            return f"skipped: run {run_id} is {run.status}"
        state_data, config_data, created = run.state, run.config, run.created_at
    if state_data is None or (state_data["generation"], state_data["phase"]) != (generation,
                                                                                  phase):
        return "stale: the run has moved on"
    # created_at tells apart a new run that reuses a deleted run's id (SQLite may reuse it).
    key = (run_id, created.isoformat(), generation, phase)
    cached = ctx.phases.get(key)
    if cached is None:
        config = RunConfig.from_stored(config_data)
        algorithm = DeepGA(config)
        state = GAState.model_validate(state_data)
        cached = ctx.phases[key] = ParsedPhase(config, algorithm, state, algorithm.ask(state))
        while len(ctx.phases) > PHASES_KEPT:
            ctx.phases.popitem(last=False)
    return cached


def _stopped(ctx: WorkerContext, run_id: int) -> bool:
    """Asked by a running chunk every few tenths of a second: was its run cancelled (or
    deleted)? The database is asked, not Redis, so a cancel is seen even after a flush; only
    the status column is read, never the (possibly large) state."""
    with ctx.sessions() as session:
        return crud.run_status(session, run_id) not in ACTIVE


def _fail(ctx: WorkerContext, run_id: int, where: str) -> None:
    with ctx.sessions() as session:
        try:
            run = crud.get_run(session, run_id)
        except NotFoundError:
            return
        if run.status in ACTIVE:
            crud.set_status(session, run_id, RunStatus.FAILED,
                            error=f"{where}:\n{traceback.format_exc()}")


# -- enqueueing and reconciling ----------------------------------------------------------

def _live(job: Job | None, connection: Redis) -> bool:
    """A job that will still run: waiting, queued, or started on a worker that is alive."""
    if job is None:
        return False
    status = job.get_status(refresh=True)
    if status in WAITING:
        return True
    if status == JobStatus.QUEUED:
        return _queued(job, connection)
    if status == JobStatus.STARTED and job.worker_name:
        return bool(connection.exists(alive_key(job.worker_name)))
    return False


def _queued(job: Job, connection: Redis) -> bool:
    """Queued and in the queue, or taken by a worker that is starting it right now.

    A job taken (in RQ's intermediate list) but not yet started is given ``TAKEN_GRACE_S``
    from the first time a reconciler sees it so; after that its worker was killed."""
    queue = Queue(job.origin or QUEUE_NAME, connection=connection)
    if connection.lpos(queue.key, job.id) is not None:
        return True
    if connection.lpos(queue.intermediate_queue_key, job.id) is None:
        # In no list: either started since its status was read, or its queue was emptied.
        return job.get_status(refresh=True) != JobStatus.QUEUED and _live(job, connection)
    # Aged by the key's TTL, so that only Redis's clock counts (workers' clocks may differ).
    if connection.set(taken_key(job.id), 1, nx=True, px=TAKEN_MARK_MS):
        return True
    left_ms = connection.pttl(taken_key(job.id))
    return left_ms > 0 and TAKEN_MARK_MS - left_ms < TAKEN_GRACE_S * 1000


def _fetch(job_id_: str, connection: Redis) -> Job | None:
    try:
        return Job.fetch(job_id_, connection=connection)
    except Exception:  # NoSuchJobError, or a job hash left half-written by a flush
        return None


def _ensure(ctx: WorkerContext, job_id_: str, task: str, args: tuple[Any, ...],
            depends_on: list[Job] | None = None, renew: bool = False) -> tuple[Job, bool]:
    """The job, enqueued again unless a live one exists (or ``renew``); True if it is new."""
    job = _fetch(job_id_, ctx.connection)
    if not renew and _live(job, ctx.connection):
        assert job is not None
        return job, False
    if job is not None:
        # Out of the intermediate list too, or RQ's clean-up fails the new job a while later.
        with ctx.connection.pipeline() as pipeline:
            pipeline.lrem(ctx.queue.intermediate_queue_key, 0, job_id_)
            pipeline.delete(taken_key(job_id_))
            pipeline.execute()
        job.delete()
    return ctx.queue.enqueue_call(task, args=args, job_id=job_id_, timeout=JOB_TIMEOUT_S,
                                  result_ttl=RESULT_TTL_S, failure_ttl=FAILURE_TTL_S,
                                  depends_on=depends_on or None), True


def enqueue_phase(run_id: int) -> str:
    """Enqueue what the run's current phase still needs: missing chunks, then the gather."""
    ctx = context()
    with ctx.sessions() as session:
        run = crud.get_run(session, run_id)
        if run.status not in ACTIVE or run.state is None:
            return f"nothing to enqueue: run {run_id} is {run.status}"
        config = RunConfig.from_stored(run.config)
        state = GAState.model_validate(run.state)
        if state.done:
            return "done"
        done = set(crud.stored_chunks(session, run_id, state.generation, state.phase))
    n_chunks = len(DeepGA(config).ask(state).chunks(config.chunk_size_for(state.phase)))
    g, phase = state.generation, state.phase.value
    ensured = [_ensure(ctx, job_id(run_id, g, phase, f"chunk{k}"), CHUNK_TASK,
                       (run_id, g, phase, k))
               for k in range(n_chunks) if k not in done]
    chunk_jobs = [job for job, _ in ensured]
    renewed = sum(new for _, new in ensured)
    gather_id = job_id(run_id, g, phase, "gather")
    # A re-created chunk job loses the old one's dependents: the gather must be renewed too.
    # So must a gather still deferred when every chunk is stored: RQ releases a dependent
    # only when each dependency *job* finishes, and a chunk whose worker was killed between
    # storing its result and reporting to RQ never does (or its job hash is gone). A chunk
    # job still live (a worker about to report it, or a re-run queued) will release it.
    stuck = (not chunk_jobs and _deferred(gather_id, ctx.connection) and not any(
        _live(_fetch(job_id(run_id, g, phase, f"chunk{k}"), ctx.connection), ctx.connection)
        for k in range(n_chunks)))
    _, gather_new = _ensure(ctx, gather_id, GATHER_TASK, (run_id, g, phase),
                            depends_on=chunk_jobs, renew=renewed > 0 or stuck)
    if not renewed and not gather_new:
        return f"{phase} {g}: all {len(chunk_jobs)} pending job(s) alive"
    if stuck and not renewed:
        return f"enqueued {phase} {g}: the gather (all chunks stored, it was still deferred)"
    return f"enqueued {phase} {g}: {renewed} chunk(s) and the gather"


def _deferred(job_id_: str, connection: Redis) -> bool:
    job = _fetch(job_id_, connection)
    return job is not None and job.get_status(refresh=True) == JobStatus.DEFERRED


def bury_dead_workers() -> list[str]:
    """Register the death of every listed worker whose incarnation has no heartbeat.

    A SIGKILLed worker never unregisters: RQ keeps its key for the job's whole timeout (24 h
    here) and lists it as busy. Its jobs are judged dead by the heartbeat already; this
    clears the listing with RQ's own helpers (``register_death``, ``clean_worker_registry``).
    Each worker sets its heartbeat before it registers with RQ, so a new one is never buried."""
    ctx = context()
    buried = []
    for worker in Worker.all(connection=ctx.connection):
        if worker.name != ctx.name and not ctx.connection.exists(alive_key(worker.name)):
            worker.register_death()
            buried.append(f"worker {worker.name}: no heartbeat, registered dead")
    clean_worker_registry(ctx.queue)
    return buried


def reconcile() -> list[str]:
    """Re-enqueue the missing work of every active run (idempotent; any worker may run it)."""
    ctx = context()
    with ctx.sessions() as session:
        runs = [(r.id, r.state is None) for r in crud.active_runs(session)]
    actions = []
    for run_id, fresh in runs:
        if fresh:
            _, new = _ensure(ctx, f"{run_job_prefix(run_id)}start", START_TASK, (run_id,))
            if new:
                actions.append(f"run {run_id}: start enqueued")
        else:
            actions.append(f"run {run_id}: {enqueue_phase(run_id)}")
    with ctx.sessions() as session:
        waiting = crud.queued_replays(session, older_than_s=REPLAY_GRACE_S)
    for replay_id in waiting:
        _, new = _ensure(ctx, replay_job_id(replay_id), REPLAY_TASK, (replay_id,))
        if new:
            actions.append(f"replay {replay_id}: enqueued again")
    return actions


__all__ = ["bury_dead_workers", "configure", "enqueue_phase", "evaluate_chunk", "gather",
           "reconcile", "replay", "start_run", "tell_and_store"]
