"""Enqueueing and reconciling: what a run's current phase still needs on the queue, and the
reconciler that any worker runs every few seconds to re-enqueue what was lost (a killed
worker's chunk, a job taken but never started, an emptied Redis)."""

from __future__ import annotations

from typing import Any

from rq import Queue, Worker
from rq.job import JobStatus
from rq.worker_registration import clean_worker_registry

from backend import api_player, crud
from backend.queue import (
    MAX_REPLAY_RESCUES,
    QUEUE_NAMES,
    REPLAY_TASK,
    REPLAY_TIMEOUT_S,
    START_TASK,
    alive_key,
    drop_jobs,
    gone_key,
    replay_job_id,
    run_job_prefix,
    taken_key,
)
from backend.status import ACTIVE, ReplayStatus
from backend.telemetry import SHOWN_FOR_S
from worker import run_log
from worker.context import WorkerContext, context
from worker.evolution.ask_tell import Phase
from worker.job_liveness import deferred, fetch, live, live_many, seen_for_ms
from worker.phases import parsed_phase

CHUNK_TASK = "worker.tasks.evaluate_chunk"
GATHER_TASK = "worker.tasks.gather"
JOB_TIMEOUT_S = 24 * 3600  # Atari chunks can take long; lost ones are found by heartbeats
RESULT_TTL_S = 600
FAILURE_TTL_S = SHOWN_FOR_S  # a failed job's traceback stays on the queue page a week
REPLAY_GRACE_S = 5  # a replay queued this long without a live job was lost with Redis
# A heartbeat missing this long is a death: a flushed or restarted Redis loses every worker's
# heartbeat key until its next beat (worker.runner.HEARTBEAT_S), and that is no death.
PLAYER_GRACE_S = 6.0
GONE_MARK_MS = 600_000  # how long a first sighting of a missing heartbeat is remembered


def job_id(run_id: int, generation: int, phase: str, part: str) -> str:
    return f"{run_job_prefix(run_id)}{generation}-{phase}-{part}"


def _ensure(ctx: WorkerContext, job_id_: str, task: str, args: tuple[Any, ...],
            numerics: str | None, renew: bool = False, timeout: int = JOB_TIMEOUT_S) -> bool:
    """Enqueue the job again unless a live one exists (or ``renew``: known not to), on the
    queue of its run's ``numerics``; True if it is new."""
    queue = ctx.queue(numerics)
    job = fetch(job_id_, ctx.connection)
    if not renew and live(job, ctx.connection):
        return False
    if job is not None:
        # Out of the intermediate list too, or RQ's clean-up fails the new job a while later.
        with ctx.connection.pipeline() as pipeline:
            pipeline.lrem(queue.intermediate_queue_key, 0, job_id_)
            pipeline.delete(taken_key(job_id_))
            pipeline.execute()
        job.delete()
    queue.enqueue_call(task, args=args, job_id=job_id_, timeout=timeout,
                       result_ttl=RESULT_TTL_S, failure_ttl=FAILURE_TTL_S)
    return True


def ensure_gather(ctx: WorkerContext, run_id: int, generation: int, phase: str,
                  numerics: str | None) -> bool:
    """The phase's gather, enqueued unless a live one exists; called once every chunk is
    stored, by the chunk job that stored the last (and by the reconciler, should that job's
    worker die before it could).

    Not an RQ dependency of the chunk jobs: RQ checks every dependency of a dependent each
    time one finishes, so a gather waiting on a 10,000-genome phase's 1,250 chunks cost
    1,250 status reads per chunk, O(N²) a phase, a fifth of a worker's samples. A gather
    enqueued twice (two last chunks stored at once) is harmless: the second finds the run
    moved on. A deferred one (enqueued so by an older version) is renewed: nothing of this
    version releases it."""
    gather_id = job_id(run_id, generation, phase, "gather")
    return _ensure(ctx, gather_id, GATHER_TASK, (run_id, generation, phase), numerics,
                   renew=deferred(gather_id, ctx.connection))


def enqueue_phase(run_id: int) -> str:
    """Enqueue what the run's current phase still needs: its missing chunks, or once every
    chunk is stored, the gather."""
    ctx = context()
    with ctx.sessions() as session:
        at = crud.run_phase(session, run_id)
    if at.status not in ACTIVE or at.generation is None:
        return f"nothing to enqueue: run {run_id} is {at.status}"
    if at.phase == Phase.DONE:
        return "done"
    loaded = parsed_phase(ctx, run_id, at)  # parsed once per worker, not every reconcile
    if loaded is None:
        return f"nothing to enqueue: run {run_id} moved past {at.phase} {at.generation} meanwhile"
    config, _, state, task, _ = loaded
    g, phase = state.generation, state.phase.value
    n_chunks = task.n_chunks(config.chunk_size_for(state.phase))
    missing = _missing(ctx, run_id, g, phase, n_chunks)
    alive = live_many([job_id(run_id, g, phase, f"chunk{k}") for k in missing], ctx.connection)
    lost = [k for k, is_live in zip(missing, alive, strict=True) if not is_live]
    if lost:  # a chunk stored since `missing` was read has a finished job: not lost
        lost = sorted(set(lost) & set(_missing(ctx, run_id, g, phase, n_chunks)))
    # Each asked again as it is enqueued: another enqueuer of this phase (its gather's
    # ``enqueue_phase``, a second reconciler) may have made it live since.
    lost = [k for k in lost if _ensure(ctx, job_id(run_id, g, phase, f"chunk{k}"), CHUNK_TASK,
                                       (run_id, g, phase, k), config.numerics)]
    gather_new = not missing and ensure_gather(ctx, run_id, g, phase, config.numerics)
    if (lost or gather_new) and not _still_active(ctx, run_id):
        # Cancelled or deleted while these were enqueued: its route dropped the run's jobs
        # before they existed, so they are dropped here. Either the route's drop comes after
        # the enqueue, or this check sees the new status: no job of the run outlives both.
        drop_jobs(ctx.settings, run_id)
        return f"dropped: run {run_id} stopped while its {phase} {g} jobs were enqueued"
    if lost:
        return f"enqueued {phase} {g}: {len(lost)} chunk(s)"
    if gather_new:
        return f"enqueued {phase} {g}: the gather (every chunk is stored)"
    return f"{phase} {g}: all {len(missing)} pending job(s) alive"


def _missing(ctx: WorkerContext, run_id: int, generation: int, phase: str, n_chunks: int
             ) -> list[int]:
    with ctx.sessions() as session:
        done = crud.stored_chunk_numbers(session, run_id, generation, phase)
    return [k for k in range(n_chunks) if k not in done]


def _still_active(ctx: WorkerContext, run_id: int) -> bool:
    with ctx.sessions() as session:
        return crud.run_status(session, run_id) in ACTIVE  # None: deleted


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
    for name in QUEUE_NAMES:
        clean_worker_registry(Queue(name, connection=ctx.connection))
    return buried


def reconcile() -> list[str]:
    """Admit sweeps' waiting runs, then re-enqueue the missing work of every active run
    (idempotent; any worker may run it)."""
    ctx = context()
    with ctx.sessions() as session:
        admitted = crud.admit_waiting(session)  # a sweep's next runs, as others ended
        runs = [(run_id, not started, numerics)
                for run_id, started, numerics in crud.active_runs(session)]
    actions = [f"run {run_id}: admitted by its sweep" for run_id in admitted]
    for run_id, fresh, numerics in runs:
        if fresh:
            new = _ensure(ctx, f"{run_job_prefix(run_id)}start", START_TASK, (run_id,),
                             numerics)
            if new:
                actions.append(f"run {run_id}: start enqueued")
        else:
            outcome = enqueue_phase(run_id)
            actions.append(f"run {run_id}: {outcome}")
            if outcome.startswith("enqueued"):  # work was missing: the run's log says so
                run_log.note(ctx.connection, run_id, ctx.name, f"reconciler: {outcome}",
                             level="warning")
    with ctx.sessions() as session:
        waiting = crud.queued_replays(session, older_than_s=REPLAY_GRACE_S)
    for replay_id, numerics in waiting:
        new = _ensure(ctx, replay_job_id(replay_id), REPLAY_TASK, (replay_id,), numerics,
                      timeout=REPLAY_TIMEOUT_S)
        if new:
            actions.append(f"replay {replay_id}: enqueued again")
    return actions + _rescue_replays(ctx)


def _rescue_replays(ctx: WorkerContext) -> list[str]:
    """Running replays whose player is gone, queued and enqueued again: nothing else would
    ever finish them. After ``MAX_REPLAY_RESCUES`` such losses a replay fails with the reason
    instead (one that kills every worker that plays it, out of memory say, must not go round
    for ever). A replay without a player (a plain ``rq worker``'s, or one started by an older
    version) is left alone: nothing says whether it still plays; so is one an API plays
    itself (``backend.api_player``)."""
    with ctx.sessions() as session:
        running = crud.played_replays(session)
    actions = []
    for replay_id, player, numerics in running:
        if api_player.is_api(player):  # no heartbeat: an API starting on its host judges it
            continue
        reason = _player_gone(ctx, replay_id, player)
        if reason is None:
            continue
        with ctx.sessions() as session:
            outcome = crud.rescue_replay(session, replay_id, player, MAX_REPLAY_RESCUES, reason)
        if outcome == ReplayStatus.QUEUED:
            # Renewed even if the old job looks live again: the database refuses its player now.
            _ensure(ctx, replay_job_id(replay_id), REPLAY_TASK, (replay_id,), numerics,
                    renew=True, timeout=REPLAY_TIMEOUT_S)
            actions.append(f"replay {replay_id}: {reason}; enqueued again")
        elif outcome == ReplayStatus.FAILED:
            actions.append(f"replay {replay_id}: {reason}; failed, rescued too often")
    return actions


def _player_gone(ctx: WorkerContext, replay_id: int, player: str) -> str | None:
    """Why ``player`` will not finish the replay: its heartbeat is gone, or its job failed
    past the replay's own handling (the database lost under its store, say); None while it
    plays on."""
    if player != ctx.name and _dead(ctx, player):
        return f"its worker {player} died while it played it"
    job = fetch(replay_job_id(replay_id), ctx.connection)
    if job is None or job.worker_name != player or job.get_status(
            refresh=True) != JobStatus.FAILED:
        return None
    result = job.latest_result()
    last = ((result.exc_string if result else None) or "").strip().splitlines()[-1:]
    return f"its job failed on {player}: {last[0] if last else 'no traceback'}"


def _dead(ctx: WorkerContext, worker_name: str) -> bool:
    """The worker's heartbeat has been missing for ``PLAYER_GRACE_S`` since a reconciler first
    saw it missing (``job_liveness.seen_for_ms``)."""
    mark = gone_key(worker_name)
    if ctx.connection.exists(alive_key(worker_name)):
        ctx.connection.delete(mark)  # back (a flushed Redis): a later death waits its grace
        return False
    seen_ms = seen_for_ms(ctx.connection, mark, GONE_MARK_MS)
    return seen_ms is not None and seen_ms >= PLAYER_GRACE_S * 1000
