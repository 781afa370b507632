"""What workers write to Redis for people to read, never for a decision: a run's log
(worker/run_log.py) and each worker's system samples (worker/system_metrics.py). Both are
capped lists that expire; losing them (a flushed Redis) loses nothing the database holds.
Their key names and sizes are defined here, once, for the writers and the API alike."""

from __future__ import annotations

import json
import logging
from typing import TYPE_CHECKING, Any

from .queue import JOB_PREFIX, connection
from .settings import Settings

if TYPE_CHECKING:
    from redis import Redis

log = logging.getLogger(__name__)

METRICS_KEEP = 360  # a worker's system samples kept: an hour at one each 10 s
METRICS_TTL_S = 2 * 3600  # a dead worker's samples go after this
METRICS_SHOWN = 90  # the samples GET /queue gives per worker (the last 15 minutes)
RUN_LOG_KEEP = 2000  # a run's newest log lines kept
# How long what the pages show from Redis lasts: a run's log, a failed job's traceback.
SHOWN_FOR_S = 7 * 24 * 3600
RUN_LOG_TTL_S = SHOWN_FOR_S


def metrics_key(worker_name: str) -> str:
    """A capped list of the worker's system samples, JSON each."""
    return f"{JOB_PREFIX}:metrics:{worker_name}"


def run_log_key(run_id: int) -> str:
    """A capped list of the run's log lines, JSON each."""
    return f"{JOB_PREFIX}:log:{run_id}"


def push_capped(connection: Redis, key: str, entry: dict[str, Any], keep: int,
                ttl_s: int) -> None:
    """Append ``entry`` (as JSON) to the list at ``key``, keep its newest ``keep`` and let it
    expire ``ttl_s`` after this write: how both writers keep what they write bounded."""
    with connection.pipeline() as pipeline:
        pipeline.rpush(key, json.dumps(entry))
        pipeline.ltrim(key, -keep, -1)
        pipeline.expire(key, ttl_s)
        pipeline.execute()


def worker_metrics(connection: Redis, worker_name: str) -> list[dict[str, Any]]:
    """The worker's newest ``METRICS_SHOWN`` samples, oldest first."""
    return [json.loads(m) for m in connection.lrange(metrics_key(worker_name),
                                                     -METRICS_SHOWN, -1)]


def run_log(settings: Settings, run_id: int, limit: int) -> list[dict[str, Any]]:
    """The run's newest ``limit`` log lines, oldest first; none without a reachable Redis."""
    if not settings.redis_url:
        return []
    from redis.exceptions import RedisError

    try:
        lines = connection(settings).lrange(run_log_key(run_id), -limit, -1)
    except RedisError as exc:
        log.warning("could not read the log of run %s: %s", run_id, exc)
        return []
    return [json.loads(line) for line in lines]
