"""A run's log for the run page: what the workers did with it, a line each (started on which
worker, each chunk stored with its episodes, frames and seconds, each phase told, a failure,
the reconciler's re-enqueues). Kept in a capped Redis list
(``backend.telemetry.run_log_key``; the newest ``RUN_LOG_KEEP`` lines, a week) and read by
``GET /runs/{id}/log``.

A courtesy like the chunks' progress: a line that cannot be written is dropped, a flushed Redis
loses the log, and nothing reads it back to decide anything; the database holds the results.
"""

from __future__ import annotations

import logging
import time

from redis import Redis
from redis.exceptions import RedisError

from backend.telemetry import RUN_LOG_KEEP, RUN_LOG_TTL_S, push_capped, run_log_key

log = logging.getLogger("hne.run_log")


def note(connection: Redis | None, run_id: int, worker: str, text: str,
         level: str = "info") -> None:
    if connection is None:
        return
    line = {"at": time.time(), "worker": worker, "level": level, "text": text}
    try:
        push_capped(connection, run_log_key(run_id), line, RUN_LOG_KEEP, RUN_LOG_TTL_S)
    except RedisError as exc:
        log.debug("run %s's log line not written: %s", run_id, exc)
