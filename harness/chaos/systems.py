"""The two systems a schedule runs against, both real processes, and what a fault needs of
each: its processes, and how it comes back.

``hne up`` (supervisor, embedded Redis, SQLite) restarts what dies by itself. Separate
``hne serve`` / ``hne worker`` processes on Postgres with a private redis-server have the
harness restart what it kills after ``RESTART_DELAY_S``, as systemd or compose would."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import TYPE_CHECKING

from harness.processes import (
    HNE,
    RedisProcess,
    children,
    free_port,
    start_api,
    start_worker,
    stop,
    wait_healthy,
)

if TYPE_CHECKING:
    from harness.chaos.outcome import Outcome

RESTART_DELAY_S = 1.0  # the harness's process manager (separate processes) restarts this late


class ChaosSystem:
    """What a fault needs from a system: its processes, and how it comes back."""

    name = "?"
    faults: tuple[str, ...] = ()
    database_url: str
    redis_url: str
    base: str

    def worker_pids(self) -> list[int]:
        raise NotImplementedError

    def api_pid(self) -> int:
        raise NotImplementedError

    def kill_redis(self) -> None:
        raise NotImplementedError

    def after_kill(self) -> None:
        """Bring back what was killed (hne up does it by itself)."""

    def restart_supervisor(self, outcome: Outcome) -> None:
        raise NotImplementedError

    def restarts_logged(self) -> int:
        """How often its own supervisor says it started a process again (0: it has none)."""
        return 0

    def close(self) -> None:
        raise NotImplementedError

    def logs(self) -> list[Path]:
        """The files its processes write their output to."""
        raise NotImplementedError

    def recent_output(self, lines: int = 15) -> str:
        """The last lines of every log: what a failure message shows of the processes."""
        tails = []
        for log in self.logs():
            text = log.read_text(errors="replace").splitlines() if log.exists() else []
            tails.append(f"--- {log.name} (last {min(lines, len(text))} of {len(text)} lines)\n"
                         + "\n".join(text[-lines:]))
        return "\n".join(tails)


class UpSystem(ChaosSystem):
    """``hne up --workers 2`` in a directory of its own: SQLite, embedded Redis."""

    name = "hne up (SQLite, embedded Redis)"
    faults = ("kill_worker", "kill_worker_twice", "kill_both_workers", "kill_api", "flushall",
              "kill_redis", "restart_supervisor")

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}/api/v1"
        self.database_url = f"sqlite:///{directory / 'data' / 'hne.db'}"
        self.redis_url = f"unix://{directory / 'data' / 'redis.sock'}"
        self.log = (directory / "supervisor.log").open("ab")
        self.env = {k: v for k, v in os.environ.items() if k not in ("REDIS_URL", "DATABASE_URL")}
        self._start()

    def _start(self) -> None:
        self.process = subprocess.Popen([*HNE, "up", "--port", str(self.port), "--workers", "2"],
                                        cwd=self.directory, env=self.env, stdout=self.log,
                                        stderr=subprocess.STDOUT)
        wait_healthy(self.base)

    def _children(self, marker: bytes) -> list[int]:
        return [pid for pid, cmd in children(self.process.pid).items() if marker in cmd]

    def worker_pids(self) -> list[int]:
        return self._children(b"\0worker\0")

    def api_pid(self) -> int:
        return self._children(b"\0serve\0")[0]

    def kill_redis(self) -> None:
        os.kill(self._children(b"redis-server")[0], signal.SIGKILL)

    def restart_supervisor(self, outcome: Outcome) -> None:
        start = time.monotonic()
        self.process.send_signal(signal.SIGTERM)
        self.process.wait(timeout=60)
        outcome.up_stop_s.append(time.monotonic() - start)
        self._start()

    def restarts_logged(self) -> int:
        return (self.directory / "supervisor.log").read_text().count("starting it again")

    def logs(self) -> list[Path]:
        return [self.directory / "supervisor.log"]

    def close(self) -> None:
        stop(self.process, timeout=30)
        self.log.close()


class SeparateSystem(ChaosSystem):
    """``hne serve`` and two ``hne worker`` processes on Postgres and a private redis-server;
    the harness restarts what it kills after ``RESTART_DELAY_S``, as a process manager would."""

    name = "separate hne worker processes (Postgres, redis-server)"
    faults = ("kill_worker", "kill_worker_twice", "kill_both_workers", "kill_api", "flushall",
              "kill_redis")

    SLOTS = ("pg-1", "pg-2")

    def __init__(self, directory: Path, database_url: str) -> None:
        self.directory = directory
        self.database_url = database_url
        self.redis = RedisProcess(directory)
        self.redis_url = self.redis.start()
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}/api/v1"
        self.api = self._serve()
        self.workers = {slot: self._work(slot) for slot in self.SLOTS}

    def _serve(self) -> subprocess.Popen:
        process = start_api(self.database_url, self.port, self.redis_url,
                            log=self.directory / "api.log")
        wait_healthy(self.base)
        return process

    def _work(self, slot: str) -> subprocess.Popen:
        return start_worker(self.redis_url, self.database_url, slot,
                            log=self.directory / f"{slot}.log")

    def logs(self) -> list[Path]:
        return [self.directory / "api.log", *(self.directory / f"{s}.log" for s in self.SLOTS)]

    def worker_pids(self) -> list[int]:
        return [p.pid for p in self.workers.values() if p.poll() is None]

    def api_pid(self) -> int:
        return self.api.pid

    def kill_redis(self) -> None:
        self.redis.kill()

    def after_kill(self) -> None:
        time.sleep(RESTART_DELAY_S)
        if self.redis.process is not None and self.redis.process.poll() is not None:
            self.redis.start()
        if self.api.poll() is not None:
            self.api = self._serve()
        for slot, process in list(self.workers.items()):
            if process.poll() is not None:
                self.workers[slot] = self._work(slot)

    def close(self) -> None:
        for process in [*self.workers.values(), self.api]:
            stop(process)
        self.redis.stop()
