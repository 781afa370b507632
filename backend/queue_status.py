"""What the queue page shows: workers, queue lengths and failed jobs, read from Redis (RQ's
registries and each worker incarnation's heartbeat key, ``queue.alive_key``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .queue import QUEUE_NAME, QUEUE_NAMES, alive_key, job_run_id, rq_queue
from .settings import Settings

if TYPE_CHECKING:
    from rq.registry import StartedJobRegistry

FAILED_SHOWN = 50
TRACEBACK_CHARS = 4000
# Each queue's counts, in the page's order, with what each one means (the page's column titles).
QUEUE_FIELDS = {
    "queued": "jobs waiting for a worker",
    "started": "jobs a worker with a heartbeat is running",
    "abandoned": "jobs started by a worker whose heartbeat is gone (killed, or a plain rq "
                 "worker): RQ fails them when their timeout passes, and the reconciler runs "
                 "again, within seconds, whatever work of theirs was not stored",
    "deferred": "jobs waiting for other jobs (enqueued so by an older version)",
    "failed": "jobs that raised, kept a week",
}


def _started(registry: StartedJobRegistry) -> dict[str, int]:
    """A queue's started jobs by their worker's heartbeat: ``started`` on a worker that beats,
    ``abandoned`` on one whose heartbeat is gone (killed, or a plain ``rq worker``, which has
    none).

    RQ lists a non-forking worker's job as started until the job's timeout (24 h here), and a
    worker killed after its chunk was stored but before RQ marked the job finished leaves one
    that nothing runs again (its work is done): counted as started, it showed work that no one
    was doing for a day. RQ fails it when its timeout passes; work it had not stored is run
    again by the reconciler long before."""
    from rq.job import Job, JobStatus

    connection = registry.connection
    job_ids = sorted(set(registry.get_job_ids()))  # an entry an execution; a job may have two
    with connection.pipeline(transaction=False) as pipeline:
        for job_id in job_ids:
            pipeline.hmget(Job.key_for(job_id), "status", "worker_name")
        rows = [[(v or b"").decode() for v in row] for row in pipeline.execute()]
    # Only jobs still marked started: an entry left by a job that finished, failed or was
    # enqueued anew since is no job in progress (RQ's own clean-up skips those too).
    workers = [worker for status, worker in rows if status == JobStatus.STARTED]
    named = sorted({name for name in workers if name})
    with connection.pipeline(transaction=False) as pipeline:
        for name in named:
            pipeline.exists(alive_key(name))
        beating = {name for name, alive in zip(named, pipeline.execute(), strict=True) if alive}
    running = sum(name in beating for name in workers)
    return {"started": running, "abandoned": len(workers) - running}


def _beat_time(value: bytes | None) -> str | None:
    """When a worker's liveness key was last renewed (its value: a Unix time; an older
    worker's "1" says only that it is alive, so now), or None when it has expired."""
    from datetime import UTC, datetime

    if value is None:
        return None
    try:
        when = datetime.fromtimestamp(float(value), UTC)
    except ValueError:
        when = datetime.now(UTC)
    return when.isoformat()


def status(settings: Settings) -> dict:
    """Workers, queue lengths and failed jobs, as the queue page shows them."""
    if not settings.redis_url:
        return {"available": False, "reason": "REDIS_URL is not set", "workers": [],
                "queues": {}, "queue_fields": QUEUE_FIELDS, "failed_jobs": []}
    from redis.exceptions import RedisError
    from rq import Worker
    from rq.job import Job
    from rq.registry import DeferredJobRegistry, FailedJobRegistry, StartedJobRegistry

    from . import telemetry

    try:
        queues = {name: rq_queue(settings, name) for name in QUEUE_NAMES}
        connection = queues[QUEUE_NAME].connection
        workers = []
        for worker in Worker.all(connection=connection):
            job = worker.get_current_job()
            beat = _beat_time(connection.get(alive_key(worker.name)))
            rq_beat = worker.last_heartbeat.isoformat() if worker.last_heartbeat else None
            workers.append({
                "name": worker.name, "hostname": worker.hostname, "pid": worker.pid,
                "queues": worker.queue_names(),
                "state": worker.get_state(), "current_job": job.id if job else None,
                "run_id": job_run_id(job.id) if job else None,
                "last_heartbeat": beat or rq_beat,
                "alive": beat is not None,
                "metrics": telemetry.worker_metrics(connection, worker.name),
            })
        failed_ids = [job_id for q in queues.values()
                      for job_id in FailedJobRegistry(queue=q).get_job_ids()]
        failed = []
        for job_id in failed_ids[:FAILED_SHOWN]:
            try:
                job = Job.fetch(job_id, connection=connection)
            except Exception:  # expired between the listing and the fetch
                continue
            failed.append({"id": job.id, "function": job.func_name, "args": list(job.args),
                           "ended_at": job.ended_at.isoformat() if job.ended_at else None,
                           "traceback": (job.exc_info or "")[-TRACEBACK_CHARS:]})
        return {
            "available": True, "workers": workers, "failed_jobs": failed,
            "queue_fields": QUEUE_FIELDS,
            "queues": {name: {
                "queued": q.count,
                **_started(StartedJobRegistry(queue=q)),
                "deferred": DeferredJobRegistry(queue=q).count,
                "failed": FailedJobRegistry(queue=q).count} for name, q in queues.items()},
        }
    except RedisError as exc:
        return {"available": False, "reason": f"Redis: {exc}", "workers": [], "queues": {},
                "queue_fields": QUEUE_FIELDS, "failed_jobs": []}
