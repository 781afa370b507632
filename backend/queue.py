"""The API's side of the job queue: it enqueues by dotted name and never imports the worker.

Redis is disposable: when it is down or unset, the run stays queued in the database and the
workers' reconciler enqueues it as soon as one runs, so the API never fails on it.
"""

from __future__ import annotations

import importlib
import logging
from typing import Any

from .settings import Settings

QUEUE_NAME = "hne"
START_TASK = "worker.tasks.start_run"
REPLAY_TASK = "worker.tasks.replay"
# Without a queue the API plays a replay itself, in its thread pool: (sessions, replay id).
LOCAL_REPLAY_TASK = "worker.replaying.execute_replay"
REPLAY_TIMEOUT_S = 3600
JOB_PREFIX = "hne"

log = logging.getLogger(__name__)


def alive_key(worker_name: str) -> str:
    """Set by each worker incarnation's heartbeat thread with a short TTL: gone soon after a
    kill, and never renewed by a restarted process (it is another incarnation, another name)."""
    return f"{JOB_PREFIX}:alive:{worker_name}"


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
    import json
    import time

    from redis.exceptions import RedisError

    try:
        entries = _queue(settings).connection.hvals(progress_key(run_id))
    except RedisError:
        return []
    fresh_after = time.time() - PROGRESS_STALE_S
    return [entry for entry in map(json.loads, entries) if entry["at"] >= fresh_after]


def run_job_prefix(run_id: int) -> str:
    return f"{JOB_PREFIX}-{run_id}-"  # RQ ids allow letters, digits, _ and -


def _queue(settings: Settings):
    from redis import Redis
    from rq import Queue

    return Queue(QUEUE_NAME, connection=Redis.from_url(settings.redis_url))


def _enqueue(settings: Settings, task: str, args: tuple, job_id: str, **options) -> bool:
    """Enqueue ``task`` by dotted name; False when no queue is set or Redis is unreachable."""
    if not settings.redis_url:
        return False
    from redis.exceptions import RedisError

    try:
        _queue(settings).enqueue_call(task, args=args, job_id=job_id, **options)
    except RedisError as exc:
        log.warning("%s not queued (the reconciler enqueues it later): %s", job_id, exc)
        return False
    return True


def enqueue_start(settings: Settings, run_id: int) -> bool:
    """Ask a worker to start (or continue) a run; False when no queue is reachable."""
    return _enqueue(settings, START_TASK, (run_id,), f"{run_job_prefix(run_id)}start",
                    result_ttl=60)


def replay_job_id(replay_id: int) -> str:
    return f"{JOB_PREFIX}-replay-{replay_id}"


def enqueue_replay(settings: Settings, replay_id: int) -> bool:
    """Ask a worker to play a replay; False when no queue is reachable (the caller runs it)."""
    return _enqueue(settings, REPLAY_TASK, (replay_id,), replay_job_id(replay_id),
                    result_ttl=600, timeout=REPLAY_TIMEOUT_S)


def drop_jobs(settings: Settings, run_id: int) -> int:
    """Remove a cancelled run's queued jobs; running ones see the status and stop."""
    if not settings.redis_url:
        return 0
    from redis.exceptions import RedisError
    from rq.exceptions import InvalidJobOperation, NoSuchJobError
    from rq.job import Job

    try:
        queue = _queue(settings)
        prefix = run_job_prefix(run_id)
        dropped = 0
        for job_id in queue.get_job_ids():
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


FAILED_SHOWN = 50
TRACEBACK_CHARS = 4000


def run_in_process(task: str, *args: Any) -> Any:
    """Run a job function in this process, found by its dotted name as a worker finds it: what
    a server without a queue does instead of enqueueing (the API imports no worker code)."""
    module, name = task.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)(*args)


def live_workers(settings: Settings) -> int:
    """Workers with a heartbeat now (0 without a queue, or when Redis does not answer)."""
    if not settings.redis_url:
        return 0
    from redis.exceptions import RedisError
    from rq import Worker

    try:
        connection = _queue(settings).connection
        return sum(bool(connection.exists(alive_key(w.name)))
                   for w in Worker.all(connection=connection))
    except RedisError:
        return 0


def status(settings: Settings) -> dict:
    """Workers, queue lengths and failed jobs, as the queue page shows them."""
    if not settings.redis_url:
        return {"available": False, "reason": "REDIS_URL is not set", "workers": [],
                "queues": {}, "failed_jobs": []}
    from redis.exceptions import RedisError
    from rq import Worker
    from rq.job import Job
    from rq.registry import DeferredJobRegistry, FailedJobRegistry, StartedJobRegistry

    try:
        queue = _queue(settings)
        connection = queue.connection
        workers = []
        for worker in Worker.all(connection=connection):
            job = worker.get_current_job()
            workers.append({
                "name": worker.name, "hostname": worker.hostname, "pid": worker.pid,
                "state": worker.get_state(), "current_job": job.id if job else None,
                "last_heartbeat": worker.last_heartbeat.isoformat()
                if worker.last_heartbeat else None,
                "alive": bool(connection.exists(alive_key(worker.name))),
            })
        failed_registry = FailedJobRegistry(queue=queue)
        failed = []
        for job_id in failed_registry.get_job_ids()[:FAILED_SHOWN]:
            try:
                job = Job.fetch(job_id, connection=connection)
            except Exception:  # expired between the listing and the fetch
                continue
            failed.append({"id": job.id, "function": job.func_name, "args": list(job.args),
                           "ended_at": job.ended_at.isoformat() if job.ended_at else None,
                           "traceback": (job.exc_info or "")[-TRACEBACK_CHARS:]})
        return {
            "available": True, "workers": workers, "failed_jobs": failed,
            "queues": {QUEUE_NAME: {
                "queued": queue.count,
                "started": StartedJobRegistry(queue=queue).count,
                "deferred": DeferredJobRegistry(queue=queue).count,
                "failed": failed_registry.count}},
        }
    except RedisError as exc:
        return {"available": False, "reason": f"Redis: {exc}", "workers": [], "queues": {},
                "failed_jobs": []}
