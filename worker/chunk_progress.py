"""How far the chunks playing now are, for the run page: written to Redis while a chunk plays.

A generation of Atari takes minutes and stores nothing until its chunks end, so each worker
writes, about once a second, the episodes its chunk has finished and the frames it has
played (``backend.queue.progress_key``; the API's ``GET /runs/{id}/progress`` reads it). The
entry goes when the chunk is stored, and the hash expires soon after a killed worker's last
word. Losing it loses nothing: the database holds every stored chunk.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable

from redis import Redis
from redis.exceptions import RedisError

from backend.queue import PROGRESS_TTL_S, progress_key
from worker import system_metrics
from worker.evolution.evaluation import EvaluationProgress

REPORT_EVERY_S = 1.0
log = logging.getLogger("hne.progress")


def field(generation: int, phase: str, chunk: int) -> str:
    return f"{generation}:{phase}:{chunk}"


def reporter(connection: Redis, run_id: int, generation: int, phase: str, chunk: int, *,
             chunks: int, phase_episodes: int, worker: str
             ) -> Callable[[EvaluationProgress], None]:
    """An ``on_progress`` for one chunk's evaluation; it writes at most once a second."""
    last = 0.0
    played = 0

    def report(progress: EvaluationProgress) -> None:
        nonlocal last, played
        system_metrics.count_frames(progress.frames - played)  # the Workers page's frames/s
        played = progress.frames
        now = time.time()
        if now - last < REPORT_EVERY_S:
            return
        last = now
        entry = {"generation": generation, "phase": phase, "chunk": chunk, "chunks": chunks,
                 "phase_episodes": phase_episodes, "worker": worker,
                 "episodes_done": progress.episodes_done, "episodes": progress.episodes,
                 "frames": progress.frames, "wall_s": progress.wall_s, "at": now}
        try:
            pipe = connection.pipeline()
            pipe.hset(progress_key(run_id), field(generation, phase, chunk), json.dumps(entry))
            pipe.expire(progress_key(run_id), PROGRESS_TTL_S)
            pipe.execute()
        except RedisError as exc:  # a courtesy: the chunk goes on
            log.debug("progress of run %s not written: %s", run_id, exc)

    return report


def clear(connection: Redis, run_id: int, generation: int, phase: str, chunk: int) -> None:
    """The chunk is stored (or abandoned): its entry goes."""
    try:
        connection.hdel(progress_key(run_id), field(generation, phase, chunk))
    except RedisError as exc:
        log.debug("progress of run %s not cleared: %s", run_id, exc)
