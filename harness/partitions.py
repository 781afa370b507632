"""Seeded schedules of network and process faults across worker hosts (harness/hosts.py), each
checked twice: the run must equal the in-process run bit for bit, and the database's recorded
history (harness/history.py) must show every chunk and generation accepted exactly once.

The host faults are harness/link_faults.py's. Each lasts longer than a worker's heartbeat TTL
(``ALIVE_TTL_S``). Cut, partitioned or paused, the host is judged dead and its chunk runs again
elsewhere (degraded, slow and lossy, it stays alive and plays on, slowly); then it is healed
and wakes up, maybe holding that chunk, which it finishes and offers to the database after the
run has moved on (the fence, ``crud.store_chunk``, must refuse it). A fault is recovered
from when, after its end, the run has stored another generation and (a host's fault) that
host has had a chunk accepted again; ``RECOVERY_LIMIT_S`` bounds that.

Used by tests/worker/test_hosts.py (one schedule) and bench/bench_hosts.py (more, one table).
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import httpx
from redis import Redis
from rq import Worker

from harness import history, link_faults
from harness.chaos.reading import RunReader, wait_for_end
from harness.hosts import Host, Lab
from harness.reference import in_process
from worker.runner import ALIVE_TTL_S

# CartPole capped at 20 steps, 8 individuals in chunks of 2: a generation is 5 chunk jobs and
# 2 gathers of very little play, so the run's pace is the queue's and the faults'. The run
# is longer than any schedule (a few generations a second at most): once the last fault is
# recovered from, the run is cancelled, and the generations it stored must equal the first as
# many of the in-process run (~0.3 s a generation on one core here), computed then. So no
# machine is too fast or too slow for the schedule.
CONFIG = {"env": {"id": "CartPole-v1", "max_episode_frames": 20}, "population_size": 8,
          "truncation": 4, "elite_candidates": 2, "validation_episodes": 2,
          "episodes_per_individual": 1, "max_generations": 100_000, "chunk_size": 2,
          "validation_chunk_size": 2, "eval_slots": 1, "seed": 35}
HOST_FAULTS = ("link_down", "partition_redis", "partition_postgres", "degrade", "pause")
SERVER_FAULTS = ("restart_redis", "restart_postgres", "kill_api")
FAULTS = HOST_FAULTS + SERVER_FAULTS
SKEW_S = (120.0, 600.0)  # one host's clock is off by this much, ahead or behind (seeded)
HOLD_S = (ALIVE_TTL_S + 1.0, ALIVE_TTL_S + 4.0)  # a host's fault lasts this long (seeded)
RESTART_DELAY_S = 1.0  # a killed server process is started again this late
RECOVERY_LIMIT_S = 60.0
CANCEL_LIMIT_S = 60.0


@dataclass
class Fault:
    name: str
    host: str = "server"
    held_s: float = 0.0
    healed_at: float = 0.0
    recovered_at: float = 0.0

    @property
    def recovery_s(self) -> float:
        return self.recovered_at - self.healed_at


@dataclass
class Outcome:
    seed: int
    faults: list[Fault] = field(default_factory=list)
    identical: bool = False
    history: history.Check = field(default_factory=history.Check)
    chunks_accepted: int = 0
    late_refused: int = 0  # chunks a woken or healed host offered after their phase ended
    status: str = ""
    wall_s: float = 0.0

    @property
    def longest_recovery_s(self) -> float:
        return max((f.recovery_s for f in self.faults), default=0.0)


def clock_skew(seed: int, hosts: int = 3) -> dict[int, float]:
    """The schedule's skewed clock: which host, and by how many seconds (Lab's ``skew_s``)."""
    rng = random.Random(f"clock-{seed}")
    return {rng.randrange(1, hosts + 1): rng.choice((-1, 1)) * rng.uniform(*SKEW_S)}


def libpq(url: str) -> str:
    return url.replace("postgresql+psycopg://", "postgresql://")


def _busy_host(lab: Lab) -> Host | None:
    """A host whose worker is playing a chunk right now (RQ's registry, read over the
    harness's own link)."""
    try:
        workers = Worker.all(connection=Redis.from_url(f"redis://{lab.head}:6379/0",
                                                       socket_timeout=2))
    except Exception:
        return None
    for worker in workers:
        job = worker.get_current_job_id()
        for host in lab.hosts:
            if job and "chunk" in job and worker.name.startswith(f"{host.slot}-"):
                return host
    return None


def _pick_host(lab: Lab, rng: random.Random) -> Host:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if (host := _busy_host(lab)) is not None:
            return host
        time.sleep(0.05)
    return rng.choice(lab.hosts)


def inject(lab: Lab, name: str, rng: random.Random) -> Fault:
    """One fault, held and healed; returns when it is over (not yet recovered from)."""
    if name in SERVER_FAULTS:
        fault = Fault(name)
        lab.kill(name.split("_", 1)[1])
        time.sleep(RESTART_DELAY_S)
        {"restart_redis": lab.start_redis, "restart_postgres": lab.start_postgres,
         "kill_api": lab.start_api}[name]()
        fault.healed_at = time.monotonic()
        return fault
    host = _pick_host(lab, rng)
    fault = Fault(name, host.slot, held_s=rng.uniform(*HOLD_S))
    if name == "pause":
        link_faults.pause(host.worker.pid, fault.held_s)
    else:
        if name == "link_down":
            link_faults.cut(lab, host)
        elif name == "degrade":
            link_faults.degrade(lab, host)
        else:
            link_faults.partition(lab, host, name.removeprefix("partition_"))
        time.sleep(fault.held_s)
        link_faults.heal(lab, host)
    fault.healed_at = time.monotonic()
    return fault


def _recovered(lab: Lab, fault: Fault, mark: int) -> bool:
    url = libpq(lab.database_url)
    return history.accepted_since(url, mark, "generation") and (
        fault.host == "server" or history.accepted_since(url, mark, "chunk", f"{fault.host}-"))


def _wait(predicate: Callable[[], object], timeout: float, what: str, lab: Lab):
    deadline = time.monotonic() + timeout
    error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            if value := predicate():
                return value
        except Exception as exc:  # a service restarting under the harness: ask again
            error = exc
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what} (last error "
                         f"{error!r})\n{recent_output(lab)}")


def recent_output(lab: Lab, lines: int = 12) -> str:
    tails = []
    for log in lab.logs():
        text = log.read_text(errors="replace").splitlines()
        tails.append(f"--- {log.name}\n" + "\n".join(text[-lines:]))
    return "\n".join(tails)


def run_schedule(lab: Lab, seed: int, faults: tuple[str, ...] = FAULTS) -> Outcome:
    """Submit the run, land ``faults`` in a seeded order (each on a busy host, held for a
    seeded time), cancel the run, and check what it stored and its history."""
    rng = random.Random(seed)
    outcome = Outcome(seed)
    order = list(faults)
    rng.shuffle(order)
    started = time.monotonic()
    run_id = httpx.post(f"{lab.api}/runs", json={"config": CONFIG}, timeout=30).json()["id"]
    reader = RunReader(lab.database_url, run_id)
    url = libpq(lab.database_url)
    try:
        _wait(lambda: reader.progress()[0] >= 1, 120, "the first generation", lab)
        for name in order:
            time.sleep(rng.uniform(0.0, 1.0))
            status = _wait(lambda: reader.progress()[1], RECOVERY_LIMIT_S, "the run's status", lab)
            assert status == "running", f"the run is {status} before {name}"
            fault = inject(lab, name, rng)
            mark = _wait(lambda: history.last_id(url) or -1, RECOVERY_LIMIT_S,
                         f"the database after {name}", lab)
            _wait(lambda f=fault, m=mark: _recovered(lab, f, m), RECOVERY_LIMIT_S,
                  f"recovery from {name} on {fault.host}", lab)
            fault.recovered_at = time.monotonic()
            outcome.faults.append(fault)
        httpx.post(f"{lab.api}/runs/{run_id}/cancel", timeout=30).raise_for_status()
        wait_for_end(reader, CANCEL_LIMIT_S, CANCEL_LIMIT_S, describe=lambda: recent_output(lab))
        outcome.status = reader.run().status
        stored = reader.generations()
        expected = reference(len(stored))
        outcome.identical = (
            [g[0] for g in stored] == expected["fitness"]
            and [g[1] for g in stored] == expected["validation"]
            and [g[2] for g in stored] == expected["frames"]
            and [g[3] for g in stored] == expected["elites"])
        events = history.read(url, run_id)
        outcome.history = history.check(events)
        outcome.chunks_accepted = sum(e.kind == "chunk" for e in events)
        outcome.late_refused = sum(log.read_text(errors="replace").count("refused: the run")
                                   for log in lab.logs())
        outcome.wall_s = time.monotonic() - started
        return outcome
    finally:
        reader.close()


def reference(generations: int) -> dict[str, list]:
    """The first ``generations`` generations of CONFIG's in-process run."""
    return in_process(CONFIG, generations)
