"""The queue page's counts, read from a real Redis as RQ's workers leave it."""

from __future__ import annotations

import pytest
from redis import Redis
from rq import Queue
from rq.executions import Execution
from rq.job import Job, JobStatus

from backend.queue import QUEUE_NAME, alive_key
from backend.queue_status import QUEUE_FIELDS, status
from backend.settings import Settings
from harness.processes import redis_server


@pytest.fixture
def redis_url(tmp_path):
    with redis_server(tmp_path) as url:
        yield url


def _started_by(queue: Queue, job_id: str, worker: str) -> None:
    """The job as a non-forking RQ worker leaves it once started: an execution listed in the
    started registry until the job's timeout, and the job marked started on the worker."""
    job = queue.enqueue_call("builtins.print", job_id=job_id, timeout=24 * 3600)
    queue.connection.lrem(queue.key, 0, job.id)
    with queue.connection.pipeline() as pipeline:
        Execution.create(job, 24 * 3600 + 60, pipeline, worker_name=worker)
        job.prepare_for_execution(worker, pipeline)
        pipeline.execute()


def test_a_job_started_by_a_worker_whose_heartbeat_is_gone_counts_as_abandoned_not_started(
        redis_url):
    """A worker killed after its chunk was stored, before RQ marked the job finished, left it
    counted as started for the job's whole 24 h timeout, work that no one was doing."""
    connection = Redis.from_url(redis_url)
    queue = Queue(QUEUE_NAME, connection=connection)
    _started_by(queue, "hne-1-0-evaluate-chunk0", "w-live")
    _started_by(queue, "hne-1-0-evaluate-chunk1", "w-killed")
    _started_by(queue, "hne-1-0-evaluate-chunk2", "w-killed")
    queue.enqueue_call("builtins.print", job_id="hne-1-0-evaluate-chunk3")
    # Entries left by jobs no longer started: one that finished since, one enqueued anew.
    _started_by(queue, "hne-1-0-evaluate-chunk4", "w-killed")
    Job.fetch("hne-1-0-evaluate-chunk4", connection=connection).set_status(JobStatus.FINISHED)
    _started_by(queue, "hne-1-0-evaluate-chunk5", "w-killed")
    queue.enqueue_call("builtins.print", job_id="hne-1-0-evaluate-chunk5")
    connection.set(alive_key("w-live"), 1, ex=6)
    body = status(Settings(redis_url=redis_url))
    assert body["queues"][QUEUE_NAME] == {"queued": 2, "started": 1, "abandoned": 2,
                                          "deferred": 0, "failed": 0}
    assert list(body["queues"][QUEUE_NAME]) == list(body["queue_fields"]) == list(QUEUE_FIELDS)
    connection.delete(alive_key("w-live"))  # killed too
    assert status(Settings(redis_url=redis_url))["queues"][QUEUE_NAME]["abandoned"] == 3
