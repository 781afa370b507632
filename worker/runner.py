"""``hne worker``: an RQ worker that keeps its decode caches and envs between jobs.

It is a non-forking ``SimpleWorker`` (a forked work horse would start cold every job), with one
torch thread (run one worker per core), torch and gymnasium loaded once, and two threads of its
own: a heartbeat (a key with a ``ALIVE_TTL_S`` expiry, renewed every ``HEARTBEAT_S``), so that a
worker killed in the middle of a long chunk is known dead within seconds (RQ's own worker key
is given the job's whole timeout when a job starts), and the reconciler, which re-enqueues
whatever an active run is missing.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid

from redis import Redis
from rq import SimpleWorker

from backend.queue import QUEUE_NAME
from backend.settings import Settings

WORKER_TTL_S = 15
ALIVE_TTL_S = 10
HEARTBEAT_S = 2
RECONCILE_S = 10  # with ALIVE_TTL_S: a killed worker's chunk runs again within ~20 s
RECONCILE_LOCK = "hne:reconciler-lock"
PARENT_ENV = "HNE_SUPERVISOR_PID"  # set by `hne up`: exit when that process is gone

log = logging.getLogger("hne.worker")


class HNEWorker(SimpleWorker):
    """SimpleWorker whose liveness does not depend on the job in progress."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("worker_ttl", WORKER_TTL_S)
        super().__init__(*args, **kwargs)
        self._stop = threading.Event()

    def start_background(self) -> None:
        threading.Thread(target=self._beat, name="hne-heartbeat", daemon=True).start()
        threading.Thread(target=self._reconcile, name="hne-reconciler", daemon=True).start()

    def _beat(self) -> None:
        from worker.tasks import alive_key

        key = alive_key(self.name)
        parent = os.environ.get(PARENT_ENV)
        while True:
            if parent is not None and os.getppid() != int(parent):
                # The supervisor (`hne up`) is gone: leave now. Work in flight is lost, and
                # the reconciler of whichever worker runs next re-enqueues it.
                os._exit(0)
            try:
                self.connection.set(key, "1", ex=ALIVE_TTL_S)
            except Exception as exc:  # Redis away: the worker retries; the loop must not die
                log.warning("heartbeat failed: %s", exc)
            if self._stop.wait(HEARTBEAT_S):
                return

    def _reconcile(self) -> None:
        from worker import tasks

        while not self._stop.wait(RECONCILE_S):
            try:
                if self.connection.set(RECONCILE_LOCK, self.name, nx=True,
                                       px=RECONCILE_S * 1000):
                    for action in tasks.reconcile():
                        log.debug("reconcile: %s", action)
            except Exception as exc:  # logged; the next round tries again
                log.warning("reconcile failed: %s", exc)

    def stop_background(self) -> None:
        self._stop.set()


def run_worker(settings: Settings, name: str | None = None, burst: bool = False) -> None:
    import torch

    torch.set_num_threads(1)
    import gymnasium  # noqa: F401  (loaded once, not in the first job)

    from worker import tasks

    if not settings.redis_url:
        raise SystemExit("hne worker: set REDIS_URL (or --redis-url)")
    connection = Redis.from_url(settings.redis_url)
    name = name or f"{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
    tasks.configure(settings, connection, name=name)
    worker = HNEWorker([QUEUE_NAME], connection=connection, name=name)
    worker.start_background()
    try:
        worker.work(burst=burst, logging_level="WARNING")
    finally:
        worker.stop_background()
