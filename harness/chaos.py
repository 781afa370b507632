"""Chaos through the real processes: a seeded schedule of faults at random moments of one run.

Two systems, both real processes: ``hne up`` (supervisor, embedded Redis, SQLite) and separate
``hne serve`` / ``hne worker`` processes on Postgres with a private redis-server (there the
harness restarts what it kills, as systemd or compose would). A schedule is every fault of the
system, in an order and with pauses drawn from the schedule's seed; each fault lands while a
chunk is in progress. After each fault the harness waits for the run's next stored generation
and records how long it took; at the end the run must equal the in-process run exactly.

Used by tests/worker/test_chaos.py and by bench/bench_chaos.py (more schedules, one table).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import random
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from redis import Redis
from rq import Worker
from sqlalchemy import create_engine, select
from sqlalchemy.orm import Session

from backend.models import Elite, Generation, Run
from harness.processes import (
    HNE,
    RedisProcess,
    alive,
    children,
    free_port,
    start_api,
    start_worker,
    stop,
    wait_healthy,
)
from harness.reference import cached, in_process

# CartPole capped at 100 steps, one env at a time: ~1-2 s a generation in-process, chunks of a
# few tenths of a second. 24 generations: every fault lands mid-generation with room to spare.
# A fault is recovered from at the first generation stored after it, and at most one more is
# stored in the pause (<= 0.6 s) before the next; while a killed API restarts (1 s delay, then
# its start) the workers play on, a few generations on a fast machine. Measured here: every
# fault of a schedule cost one generation, the last recovered at generation 8 (the faults'
# `generation` in an outcome); a machine twice as fast might need ~16. A run that ends before
# its last fault fails, saying so ("make it longer"); after the last fault the run plays on
# to its end, which is all the tail costs.
CONFIG = {"env": {"id": "CartPole-v1", "max_episode_frames": 100}, "population_size": 16,
          "truncation": 4, "elite_candidates": 3, "validation_episodes": 5,
          "episodes_per_individual": 3, "max_generations": 24, "chunk_size": 4,
          "validation_chunk_size": 8, "eval_slots": 1, "seed": 11}
RECOVERY_LIMIT_S = 60.0  # from the end of a fault's own cost to the next stored generation
RESTART_DELAY_S = 1.0  # the harness's process manager (separate processes) restarts this late
UP_STOP_LIMIT_S = 10.0
# After the last fault the run plays on to its end at whatever speed the machine gives (a CI
# machine ran this suite two to four times slower than a quiet one): it fails only if no
# generation is stored for this long (stuck, not slow), or after TAIL_LIMIT_S in all.
STALL_LIMIT_S = RECOVERY_LIMIT_S + 60
TAIL_LIMIT_S = 1800.0


@dataclass
class Fault:
    name: str
    injected_at: float = 0.0
    ready_at: float = 0.0  # when the fault's own cost was paid (e.g. the supervisor is up)
    recovered_at: float = 0.0
    generation: int = 0  # generations stored when it was recovered from

    @property
    def recovery_s(self) -> float:
        return self.recovered_at - self.ready_at


@dataclass
class Outcome:
    system: str
    seed: int
    faults: list[Fault] = field(default_factory=list)
    identical: bool = False
    status: str = ""
    error: str | None = None
    wall_s: float = 0.0
    longest_gap_s: float = 0.0
    restarts_logged: int = 0
    up_stop_s: list[float] = field(default_factory=list)

    @property
    def longest_recovery_s(self) -> float:
        return max((f.recovery_s for f in self.faults), default=0.0)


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


# -- reading the run from the database (the API may be down mid-fault) ----------------------

class RunReader:
    def __init__(self, database_url: str, run_id: int) -> None:
        self.engine = create_engine(database_url, pool_pre_ping=True)  # a restarted database
        self.run_id = run_id

    def progress(self) -> tuple[int, str]:
        with Session(self.engine) as session:
            row = session.execute(select(Run.generations_done, Run.status)
                                  .where(Run.id == self.run_id)).one()
        return int(row[0]), str(row[1])

    def run(self) -> Run:
        with Session(self.engine, expire_on_commit=False) as session:
            return session.get(Run, self.run_id)

    def generations(self) -> list[tuple[list[float], float, int, dict, float]]:
        with Session(self.engine) as session:
            gens = session.scalars(select(Generation).where(Generation.run_id == self.run_id)
                                   .order_by(Generation.index)).all()
            elites = {e.generation: e.genome for e in session.scalars(
                select(Elite).where(Elite.run_id == self.run_id))}
            return [(np.frombuffer(g.fitness, dtype="<f8").tolist(), g.elite_validation_mean,
                     g.frames_total, elites[g.index], g.created_at.timestamp()) for g in gens]

    def close(self) -> None:
        self.engine.dispose()


# -- the schedule -----------------------------------------------------------------------------

def _wait(predicate, timeout: float, what: str, every: float = 0.02, describe=None):
    deadline = time.monotonic() + timeout
    error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
        except Exception as exc:  # Redis or the database restarting under us: ask again
            value, error = None, exc
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what} (last error: "
                         f"{error!r}; {describe() if describe else ''})")


def wait_for_end(reader: RunReader, stall_s: float, most_s: float, describe) -> None:
    """Until the run is no longer running; an error if it stalls for ``stall_s``."""
    start = last_change = time.monotonic()
    seen = -1
    while True:
        try:
            done, status = reader.progress()
        except Exception:  # the database restarting under us: ask again
            done, status = seen, "running"
        if status != "running":
            return
        now = time.monotonic()
        if done != seen:
            seen, last_change = done, now
        if now - last_change > stall_s or now - start > most_s:
            what = (f"no generation stored for {now - last_change:.0f} s" if
                    now - last_change > stall_s else f"not done after {now - start:.0f} s")
            raise AssertionError(f"the run's end: {what} (at generation {seen}; "
                                 f"{describe()})")
        time.sleep(0.1)


def _busy_chunk_worker(system: ChaosSystem) -> int | None:
    """The pid of a live worker of this system that is evaluating a chunk right now."""
    live = set(system.worker_pids())
    for worker in Worker.all(connection=Redis.from_url(system.redis_url)):
        job_id = worker.get_current_job_id()
        if job_id and "chunk" in job_id and worker.pid in live and alive(worker.pid):
            return worker.pid
    return None


def _snapshot(system: ChaosSystem) -> str:
    try:
        listed = [(w.name, w.pid, w.get_current_job_id()) for w in
                  Worker.all(connection=Redis.from_url(system.redis_url))]
    except Exception as exc:
        listed = repr(exc)
    return f"worker processes {system.worker_pids()}, RQ lists {listed}"


def _jobs_snapshot(system: ChaosSystem, run_id: int) -> str:
    """Every job of the run that Redis holds: status, worker, and which list holds it."""
    from rq import Queue
    from rq.job import Job

    try:
        connection = Redis.from_url(system.redis_url)
        queue = Queue("hne", connection=connection)
        waiting = {i.decode() for i in connection.lrange(queue.key, 0, -1)}
        taken = {i.decode() for i in connection.lrange(queue.intermediate_queue_key, 0, -1)}
        jobs = []
        for key in sorted(connection.scan_iter(f"rq:job:hne-{run_id}-*")):
            job = Job.fetch(key.decode().removeprefix("rq:job:"), connection=connection)
            where = "queue" if job.id in waiting else "taken" if job.id in taken else "-"
            jobs.append(f"{job.id} {job.get_status()} {job.worker_name} {where}")
        return f"jobs: {jobs}; {_snapshot(system)}"
    except Exception as exc:
        return f"jobs unknown ({exc!r})"


def _described(system: ChaosSystem, run_id: int) -> str:
    return f"{_jobs_snapshot(system, run_id)}\n{system.recent_output()}"


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)


def inject(system: ChaosSystem, name: str, reader: RunReader, outcome: Outcome) -> None:
    """One fault, landed while a chunk is in progress."""
    busy = _wait(lambda: _busy_chunk_worker(system), 120, f"a chunk in progress ({name})",
                 describe=lambda: _snapshot(system))
    if name == "kill_worker":
        _kill(busy)
    elif name == "kill_worker_twice":
        _kill(busy)
        system.after_kill()
        # The next chunk any worker starts (the re-run one, or the next one): killed too.
        again = _wait(lambda: _busy_chunk_worker(system), 120, "a second chunk in progress")
        _kill(again)
    elif name == "kill_both_workers":
        for pid in system.worker_pids():
            _kill(pid)
    elif name == "kill_api":
        _kill(system.api_pid())
    elif name == "flushall":
        Redis.from_url(system.redis_url).flushall()
    elif name == "kill_redis":
        system.kill_redis()
    elif name == "restart_supervisor":
        system.restart_supervisor(outcome)
    else:
        raise ValueError(name)
    system.after_kill()


def run_schedule(system: ChaosSystem, seed: int, reference: Callable[[], dict[str, list]]
                 ) -> Outcome:
    """Submit the run, land every fault of the system in a seeded order, wait for the end, and
    compare it with ``reference()``: asked for only then, so that a test process computes the
    (cached) reference while no system of its own is running, or finds it computed."""
    import httpx

    rng = random.Random(seed)
    outcome = Outcome(system.name, seed)
    order = list(system.faults)
    rng.shuffle(order)
    started = time.monotonic()
    run_id = httpx.post(f"{system.base}/runs", json={"config": CONFIG}, timeout=30).json()["id"]
    reader = RunReader(system.database_url, run_id)
    try:
        _wait(lambda: reader.progress()[0] >= 1, 120, "the first generation")
        for name in order:
            time.sleep(rng.uniform(0.0, 0.6))
            done_before, status = reader.progress()
            assert status == "running", f"the run is {status} before {name}: make it longer"
            fault = Fault(name, injected_at=time.monotonic())
            inject(system, name, reader, outcome)
            fault.ready_at = time.monotonic()
            _wait(lambda before=done_before: (p := reader.progress())[0] > before
                  or p[1] != "running", RECOVERY_LIMIT_S + 60, f"a generation after {name}",
                  every=0.05, describe=lambda: _described(system, run_id))
            fault.recovered_at = time.monotonic()
            fault.generation = reader.progress()[0]
            outcome.faults.append(fault)
        wait_for_end(reader, STALL_LIMIT_S, TAIL_LIMIT_S,
                      describe=lambda: _described(system, run_id))
        run = reader.run()
        outcome.status, outcome.error = run.status, run.error
        stored = reader.generations()
        expected = reference()
        outcome.identical = (
            [g[0] for g in stored] == expected["fitness"]
            and [g[1] for g in stored] == expected["validation"]
            and [g[2] for g in stored] == expected["frames"]
            and [g[3] for g in stored] == expected["elites"])
        stamps = [g[4] for g in stored]
        outcome.longest_gap_s = max((b - a for a, b in itertools.pairwise(stamps)),
                                    default=0.0)
        outcome.wall_s = time.monotonic() - started
        if isinstance(system, UpSystem):
            outcome.restarts_logged = system.restarts_logged()
        return outcome
    finally:
        reader.close()


def reference_run() -> dict[str, list]:
    """The in-process run of CONFIG: what every schedule must end with. Computed once for
    this code and config and reused (harness/reference.py): every schedule of the suite and
    of bench/bench_chaos.py reads the same result.

    On one torch thread, as a worker plays it: the result is the same, at half the CPU (a
    CI machine took 524 s for what takes 130 s here; one thread cannot oversubscribe it)."""
    return cached(CONFIG, "chaos-reference", play_reference)


def play_reference() -> dict[str, list]:
    """The in-process run of CONFIG, computed now (bench/bench_chaos.py times it)."""
    return in_process(CONFIG)
