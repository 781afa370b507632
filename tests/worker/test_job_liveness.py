"""A phase's jobs judged live or lost in one pass (worker/job_liveness.py), on a real Redis."""

from __future__ import annotations

from redis import Redis
from rq import Queue
from rq.job import JobStatus

from backend.queue import QUEUE_NAME, alive_key, taken_key
from harness.processes import redis_server
from worker import job_liveness


def _jobs(connection: Redis) -> dict[str, bool]:
    """One job in each state the reconciler meets, and whether it will still run."""
    queue = Queue(QUEUE_NAME, connection=connection)
    made = {name: queue.enqueue_call("builtins.print", job_id=name) for name in (
        "queued", "started-alive", "started-dead", "finished", "failed", "taken", "vanished")}
    queue.enqueue_call("builtins.print", job_id="deferred", depends_on=made["queued"])
    connection.set(alive_key("w-alive"), 1)
    for name, worker in (("started-alive", "w-alive"), ("started-dead", "w-dead")):
        connection.lrem(queue.key, 0, name)
        made[name].worker_name = worker
        made[name].save()
        made[name].set_status(JobStatus.STARTED)
    for name, status in (("finished", JobStatus.FINISHED), ("failed", JobStatus.FAILED)):
        connection.lrem(queue.key, 0, name)
        made[name].set_status(status)
    connection.lrem(queue.key, 0, "taken")  # taken by a worker, first seen just now
    connection.rpush(queue.intermediate_queue_key, "taken")
    connection.lrem(queue.key, 0, "vanished")  # "queued" in no list: its queue was emptied
    return {"queued": True, "deferred": True, "started-alive": True, "started-dead": False,
            "finished": False, "failed": False, "taken": True, "vanished": False,
            "never-enqueued": False}


def test_live_many_judges_every_job_as_live_judges_it_alone(tmp_path):
    with redis_server(tmp_path) as url:
        connection = Redis.from_url(url)
        expected = _jobs(connection)
        names = list(expected)
        many = dict(zip(names, job_liveness.live_many(names, connection), strict=True))
        connection.delete(taken_key("taken"))  # live_many's first sighting, forgotten
        alone = {name: job_liveness.live(job_liveness.fetch(name, connection), connection)
                 for name in names}
    assert many == expected
    assert alone == expected


def test_live_many_of_no_jobs_asks_nothing(tmp_path):
    with redis_server(tmp_path) as url:
        assert job_liveness.live_many([], Redis.from_url(url)) == []
