"""A worker's system metrics over time, for the Workers page: its process's CPU use, resident
memory and the frames its chunks played, sampled every ``SAMPLE_EVERY_S`` by the heartbeat
thread into a capped Redis list (``backend.telemetry.metrics_key``; the last hour). A
display only: losing it (a flushed Redis) loses nothing, and no decision reads it.

CPU is the process's CPU seconds per wall second (100% = one core busy), from
``time.process_time``; memory is the resident set from ``/proc/self/statm`` (Linux), else the
peak from ``resource``; frames are what the chunks playing here reported
(``worker/chunk_progress.py``), so a chunk's last second before it is stored may land in the
next sample."""

from __future__ import annotations

import os
import resource
import threading
import time

from redis import Redis

from backend.telemetry import METRICS_KEEP, METRICS_TTL_S, metrics_key, push_capped

SAMPLE_EVERY_S = 10.0

_lock = threading.Lock()
_frames = 0


def count_frames(frames: int) -> None:
    """Frames a chunk played since it last said (any thread)."""
    global _frames
    if frames > 0:
        with _lock:
            _frames += frames


def _rss_mb() -> float:
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


class Sampler:
    """Owned by one worker's heartbeat thread: ``maybe_sample`` every beat, a sample every
    ``SAMPLE_EVERY_S``."""

    def __init__(self, connection: Redis, worker: str) -> None:
        self.connection, self.worker = connection, worker
        self.wall, self.cpu = time.time(), time.process_time()
        with _lock:
            self.frames = _frames

    def maybe_sample(self) -> dict | None:
        now = time.time()
        if now - self.wall < SAMPLE_EVERY_S:
            return None
        cpu = time.process_time()
        with _lock:
            frames = _frames
        wall = now - self.wall
        sample = {"at": now, "cpu_percent": round(100 * (cpu - self.cpu) / wall, 1),
                  "rss_mb": round(_rss_mb(), 1),
                  "frames_per_s": round((frames - self.frames) / wall, 1)}
        self.wall, self.cpu, self.frames = now, cpu, frames
        push_capped(self.connection, metrics_key(self.worker), sample, METRICS_KEEP,
                    METRICS_TTL_S)
        return sample
