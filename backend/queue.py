"""The API's side of the job queue: it enqueues by dotted name and never imports the worker.

Redis is disposable: when it is down or unset, the run stays queued in the database and the
workers' reconciler enqueues it as soon as one runs, so the API never fails on it.
"""

from __future__ import annotations

import importlib
import json
import logging
from collections.abc import Callable
from typing import Any

from .exceptions import InvalidRequestError
from .settings import Settings

QUEUE_NAME = "hne"
# Runs whose numerics is bf16 run only on workers of that process profile (worker/numerics.py),
# which take jobs from this queue alone: one process cannot give both profiles' returns.
BF16_QUEUE = "hne-bf16"
QUEUE_NAMES = (QUEUE_NAME, BF16_QUEUE)
START_TASK = "worker.tasks.start_run"
REPLAY_TASK = "worker.tasks.replay"
# Without a queue the API plays a replay itself, in its thread pool: (sessions, replay id).
LOCAL_REPLAY_TASK = "worker.replaying.execute_replay"
REPLAY_TIMEOUT_S = 3600
MAX_REPLAY_RESCUES = 3  # times a replay whose player died is played again before it fails
JOB_PREFIX = "hne"

log = logging.getLogger(__name__)


def alive_key(worker_name: str) -> str:
    """Set by each worker incarnation's heartbeat thread with a short TTL: gone soon after a
    kill, and never renewed by a restarted process (it is another incarnation, another name)."""
    return f"{JOB_PREFIX}:alive:{worker_name}"


def gone_key(worker_name: str) -> str:
    """When a reconciler first found a worker's heartbeat missing (worker.reconciling)."""
    return f"{JOB_PREFIX}:gone:{worker_name}"


def taken_key(job_id: str) -> str:
    """When a reconciler first saw a job taken off the queue but not yet started."""
    return f"{JOB_PREFIX}:taken:{job_id}"


def progress_key(run_id: int) -> str:
    """A hash of the run's chunks playing now, ``generation:phase:chunk`` -> JSON, written by
    the workers that play them (worker/chunk_progress.py) and dropped once a chunk is stored;
    it expires with the run's last report, so a killed worker's entry does not stay."""
    return f"{JOB_PREFIX}:progress:{run_id}"


PROGRESS_TTL_S = 60
PROGRESS_STALE_S = 10  # an entry not renewed for this long is a worker's last word: ignored


def chunks_playing(settings: Settings, run_id: int) -> list[dict[str, Any]]:
    """What the run's workers last said about the chunks they are playing (empty without a
    queue, or when Redis does not answer: progress is a courtesy, the database the truth)."""
    if not settings.redis_url:
        return []
    import time

    from redis.exceptions import RedisError

    try:
        entries = rq_queue(settings).connection.hvals(progress_key(run_id))
    except RedisError:
        return []
    fresh_after = time.time() - PROGRESS_STALE_S
    return [entry for entry in map(json.loads, entries) if entry["at"] >= fresh_after]


def queue_name(numerics: str | None) -> str:
    """The queue of every job (start, chunks, gathers, replays) of a run with this
    ``numerics``; a stored config without the field is a portable one."""
    return BF16_QUEUE if numerics == "bf16" else QUEUE_NAME


def run_job_prefix(run_id: int) -> str:
    return f"{JOB_PREFIX}-{run_id}-"  # RQ ids allow letters, digits, _ and -


def rq_queue(settings: Settings, name: str = QUEUE_NAME):
    from redis import Redis
    from rq import Queue

    return Queue(name, connection=Redis.from_url(settings.redis_url))


def connection(settings: Settings):
    """The queue's Redis connection (``settings.redis_url`` must be set)."""
    return rq_queue(settings).connection


def _enqueue(settings: Settings, task: str, args: tuple, job_id: str, numerics: str | None,
             **options) -> bool:
    """Enqueue ``task`` by dotted name; False when no queue is set or Redis is unreachable."""
    if not settings.redis_url:
        return False
    from redis.exceptions import RedisError

    try:
        rq_queue(settings, queue_name(numerics)).enqueue_call(task, args=args, job_id=job_id,
                                                              **options)
    except RedisError as exc:
        log.warning("%s not queued (the reconciler enqueues it later): %s", job_id, exc)
        return False
    return True


def enqueue_start(settings: Settings, run_id: int, numerics: str | None) -> bool:
    """Ask a worker to start (or continue) a run; False when no queue is reachable."""
    return _enqueue(settings, START_TASK, (run_id,), f"{run_job_prefix(run_id)}start",
                    numerics, result_ttl=60)


def replay_job_id(replay_id: int) -> str:
    return f"{JOB_PREFIX}-replay-{replay_id}"


def enqueue_replay(settings: Settings, replay_id: int, numerics: str | None) -> bool:
    """Ask a worker to play a replay; False when no queue is reachable (the caller runs it)."""
    return _enqueue(settings, REPLAY_TASK, (replay_id,), replay_job_id(replay_id), numerics,
                    result_ttl=600, timeout=REPLAY_TIMEOUT_S)


def drop_jobs(settings: Settings, run_id: int) -> int:
    """Remove a cancelled run's queued jobs and its deferred ones (a gather waiting on chunks
    that will now never finish: RQ would keep it deferred for ever, and the Workers page
    count it); running ones see the status and stop."""
    if not settings.redis_url:
        return 0
    from redis.exceptions import RedisError
    from rq.exceptions import InvalidJobOperation, NoSuchJobError
    from rq.job import Job
    from rq.registry import DeferredJobRegistry

    try:
        prefix = run_job_prefix(run_id)
        dropped = 0
        for name in QUEUE_NAMES:
            queue = rq_queue(settings, name)
            waiting = [*queue.get_job_ids(), *DeferredJobRegistry(queue=queue).get_job_ids()]
            for job_id in waiting:
                if job_id.startswith(prefix):
                    try:
                        Job.fetch(job_id, connection=queue.connection).cancel()
                    except (NoSuchJobError, InvalidJobOperation):
                        continue  # gone meanwhile, or cancelled already (a repeated cancel)
                    dropped += 1
        return dropped
    except RedisError as exc:
        log.warning("could not drop the jobs of run %s: %s", run_id, exc)
        return 0


def run_in_process(task: str, *args: Any) -> Any:
    """Run a job function in this process, found by its dotted name as a worker finds it: what
    a server without a queue does instead of enqueueing (the API imports no worker code)."""
    module, name = task.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)(*args)


def job_run_id(job_id: str) -> int | None:
    """The run a job belongs to (``run_job_prefix``), None for a replay's job."""
    rest = job_id.removeprefix(f"{JOB_PREFIX}-")
    head = rest.split("-", 1)[0]
    return int(head) if rest != job_id and head.isdigit() else None


def live_workers(settings: Settings, numerics: str | None = None) -> int:
    """Workers with a heartbeat now (0 without a queue, or when Redis does not answer); with
    ``numerics``, only those that take its runs' jobs."""
    if not settings.redis_url:
        return 0
    from redis.exceptions import RedisError
    from rq import Worker

    try:
        queue = rq_queue(settings, queue_name(numerics))
        listed = (Worker.all(queue=queue) if numerics is not None
                  else Worker.all(connection=queue.connection))
        return sum(bool(queue.connection.exists(alive_key(w.name))) for w in listed)
    except RedisError:
        return 0


def admitter(settings: Settings) -> Callable[[str, str], None]:
    """What the store calls with a run's numerics before storing a run or replay
    (``crud.Admit``): it refuses the bf16 profile where no live worker could play it, whose
    jobs would otherwise wait, unexplained, on a queue that only such a worker reads."""

    def admit(numerics: str, field: str) -> None:
        if numerics != "bf16" or live_workers(settings, numerics):
            return
        where = ("no worker of that profile is connected" if settings.redis_url
                 else "this server has no queue (REDIS_URL)")
        raise InvalidRequestError(
            f"{field}: numerics 'bf16' runs only on workers started with `hne worker "
            f"--numerics bf16` on a CPU with AMX, and {where}; choose 'fp32', or start such "
            "a worker first", field=field)

    return admit
