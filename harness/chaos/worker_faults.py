"""Faults of the queue's workers: one SIGKILLed mid-chunk, one killed twice in a row (the chunk
it was playing and the next one any worker starts), both killed at once.

A killed worker's chunk is found dead by its incarnation's heartbeat and enqueued again by the
reconciler (worker/runner.py); the run must lose nothing."""

from __future__ import annotations

import contextlib
import os
import signal
from typing import TYPE_CHECKING

from redis import Redis
from rq import Worker

from harness.chaos.reading import poll
from harness.processes import alive

if TYPE_CHECKING:
    from harness.chaos.outcome import Outcome
    from harness.chaos.systems import ChaosSystem


def busy_chunk_worker(system: ChaosSystem) -> int | None:
    """The pid of a live worker of this system that is evaluating a chunk right now."""
    live = set(system.worker_pids())
    for worker in Worker.all(connection=Redis.from_url(system.redis_url)):
        job_id = worker.get_current_job_id()
        if job_id and "chunk" in job_id and worker.pid in live and alive(worker.pid):
            return worker.pid
    return None


def snapshot(system: ChaosSystem) -> str:
    """The system's worker processes and what RQ says each is doing."""
    try:
        listed = [(w.name, w.pid, w.get_current_job_id()) for w in
                  Worker.all(connection=Redis.from_url(system.redis_url))]
    except Exception as exc:
        listed = repr(exc)
    return f"worker processes {system.worker_pids()}, RQ lists {listed}"


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)


def kill_worker(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    _kill(busy)


def kill_worker_twice(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    _kill(busy)
    system.after_kill()
    # The next chunk any worker starts (the re-run one, or the next one): killed too.
    _kill(poll(lambda: busy_chunk_worker(system), 120, "a second chunk in progress"))


def kill_both_workers(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    for pid in system.worker_pids():
        _kill(pid)


FAULTS = {"kill_worker": kill_worker, "kill_worker_twice": kill_worker_twice,
          "kill_both_workers": kill_both_workers}
