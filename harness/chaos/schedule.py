"""A seeded schedule of faults at random moments of one run, and schedules side by side.

A schedule is every fault of its system, in an order and with pauses drawn from the
schedule's seed; each fault lands while a chunk is in progress. After each fault the harness
waits for the run's next stored generation and records how long it took. Once the last fault
is recovered from, the run plays ``TAIL_GENERATIONS`` more without a stall and is cancelled;
the generations it stored must equal as many of the in-process run, exactly. So no machine is
too fast or too slow for a schedule (a fixed-length run that a fast machine finished before
its last fault would prove nothing), and no generation is played that nothing checks.
"""

from __future__ import annotations

import itertools
import random
import threading
import time
from collections.abc import Callable, Mapping

import httpx

from harness.chaos.outcome import Fault, Outcome
from harness.chaos.reading import RunReader, poll, wait_for_end, wait_for_generations
from harness.chaos.redis_faults import FAULTS as REDIS_FAULTS
from harness.chaos.server_faults import FAULTS as SERVER_FAULTS
from harness.chaos.systems import ChaosSystem
from harness.chaos.worker_faults import FAULTS as WORKER_FAULTS
from harness.chaos.worker_faults import busy_chunk_worker, snapshot
from harness.processes import wait_healthy
from harness.reference import cached, in_process

# CartPole capped at 100 steps, one env at a time: 8 individuals of 2 episodes in chunks of
# 2, then 2 candidates' 3 validation episodes in chunks of 3 — 4 + 2 chunk jobs a generation,
# each up to 400 steps (tenths of a second), so a fault always finds a chunk to land in, at
# about a third of the CPU a generation of the earlier N = 16, 3-episode run took. The run is
# longer than any schedule: it is cancelled after the tail.
CONFIG = {"env": {"id": "CartPole-v1", "max_episode_frames": 100}, "population_size": 8,
          "truncation": 2, "elite_candidates": 2, "validation_episodes": 3,
          "episodes_per_individual": 2, "max_generations": 100_000, "chunk_size": 2,
          "validation_chunk_size": 3, "eval_slots": 1, "seed": 11}
FAULTS: dict[str, Callable[[ChaosSystem, int, Outcome], None]] = {
    **WORKER_FAULTS, **SERVER_FAULTS, **REDIS_FAULTS}
RECOVERY_LIMIT_S = 60.0  # from the end of a fault's own cost to the next stored generation
UP_STOP_LIMIT_S = 10.0
# After the last fault the run plays this many more generations (the system is whole again:
# every process restarted, the queue rebuilt) before it is cancelled. A loaded CI machine is
# slow, never silent: the tail fails only if no generation is stored for STALL_LIMIT_S.
TAIL_GENERATIONS = 2
STALL_LIMIT_S = RECOVERY_LIMIT_S + 60
TAIL_LIMIT_S = 1800.0
CANCEL_LIMIT_S = 60.0
# The in-process reference is computed once for this many generations and cached; a schedule
# that stored more (a fast machine) has its longer prefix computed for it.
REFERENCE_GENERATIONS = 24


def _jobs_snapshot(system: ChaosSystem, run_id: int) -> str:
    """Every job of the run that Redis holds: status, worker, and which list holds it."""
    from redis import Redis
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
        return f"jobs: {jobs}; {snapshot(system)}"
    except Exception as exc:
        return f"jobs unknown ({exc!r})"


def _described(system: ChaosSystem, run_id: int) -> str:
    return f"{_jobs_snapshot(system, run_id)}\n{system.recent_output()}"


def inject(system: ChaosSystem, name: str, outcome: Outcome) -> None:
    """One fault, landed while a chunk is in progress; returns once its own cost is paid."""
    busy = poll(lambda: busy_chunk_worker(system), 120,
                f"a chunk in progress ({name})", describe=lambda: snapshot(system))
    FAULTS[name](system, busy, outcome)
    system.after_kill()


def _cancel(system: ChaosSystem, run_id: int) -> None:
    """Cancel the run through the API (restarted by now, maybe still starting)."""
    wait_healthy(system.base, timeout=CANCEL_LIMIT_S)
    httpx.post(f"{system.base}/runs/{run_id}/cancel", timeout=30).raise_for_status()


def run_schedule(system: ChaosSystem, seed: int,
                 reference: Callable[[int], Mapping[str, list]] | None = None) -> Outcome:
    """Submit the run, land every fault of the system in a seeded order, play the tail, cancel,
    and compare what was stored with ``reference(generations)`` (``reference_run`` unless
    given): asked for only at the end, so that a test computes the (cached) reference after
    its system's run, or finds it computed."""
    reference = reference or reference_run
    rng = random.Random(seed)
    outcome = Outcome(system.name, seed)
    order = list(system.faults)
    rng.shuffle(order)
    started = time.monotonic()
    run_id = httpx.post(f"{system.base}/runs", json={"config": CONFIG}, timeout=30).json()["id"]
    reader = RunReader(system.database_url, run_id)
    try:
        poll(lambda: reader.progress()[0] >= 1, 120, "the first generation")
        for name in order:
            time.sleep(rng.uniform(0.0, 0.6))
            done_before, status = reader.progress()
            assert status == "running", f"the run is {status} before {name}"
            fault = Fault(name, injected_at=time.monotonic())
            inject(system, name, outcome)
            fault.ready_at = time.monotonic()
            poll(lambda before=done_before: (p := reader.progress())[0] > before
                 or p[1] != "running", RECOVERY_LIMIT_S + 60, f"a generation after {name}",
                 every=0.05, describe=lambda: _described(system, run_id))
            fault.recovered_at = time.monotonic()
            fault.generation = reader.progress()[0]
            outcome.faults.append(fault)
        tail = outcome.faults[-1].generation + TAIL_GENERATIONS
        wait_for_generations(reader, tail, STALL_LIMIT_S, TAIL_LIMIT_S,
                             describe=lambda: _described(system, run_id))
        _cancel(system, run_id)
        wait_for_end(reader, CANCEL_LIMIT_S, CANCEL_LIMIT_S,
                     describe=lambda: _described(system, run_id))
        run = reader.run()
        outcome.status, outcome.error = run.status, run.error
        stored = reader.generations()
        outcome.generations = len(stored)
        expected = reference(len(stored))
        outcome.identical = len(stored) >= tail and (
            [g[0] for g in stored] == expected["fitness"]
            and [g[1] for g in stored] == expected["validation"]
            and [g[2] for g in stored] == expected["frames"]
            and [g[3] for g in stored] == expected["elites"])
        stamps = [g[4] for g in stored]
        outcome.longest_gap_s = max((b - a for a, b in itertools.pairwise(stamps)),
                                    default=0.0)
        outcome.wall_s = time.monotonic() - started
        outcome.restarts_logged = system.restarts_logged()
        return outcome
    finally:
        reader.close()


def side_by_side(systems: Mapping[int, ChaosSystem],
                 reference: Callable[[int], Mapping[str, list]] | None = None
                 ) -> dict[int, Outcome | BaseException]:
    """One schedule per seed, each on its own system, all at once (one thread each): most of
    a schedule is waiting (a heartbeat to expire, a process to restart), which overlaps; each
    system has its own database, Redis and ports, so no fault of one reaches another. What
    each ended with: its outcome, or the error that stopped it."""
    results: dict[int, Outcome | BaseException] = {}

    def one(seed: int, system: ChaosSystem) -> None:
        try:
            results[seed] = run_schedule(system, seed, reference)
        except BaseException as exc:  # reported with the others, by seed
            results[seed] = exc

    threads = [threading.Thread(target=one, args=item, name=f"chaos-{item[0]}")
               for item in systems.items()]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return results


def reference_run(generations: int) -> dict[str, list]:
    """The first ``generations`` of CONFIG's in-process run: what a schedule must have stored.
    Computed once for this code and config (``REFERENCE_GENERATIONS`` of them) and reused
    (harness/reference.py): every schedule of the suite and of bench/bench_chaos.py reads
    the same result. On one torch thread, as a worker plays it."""
    if generations > REFERENCE_GENERATIONS:
        return in_process(CONFIG, generations)
    full = cached({**CONFIG, "reference_generations": REFERENCE_GENERATIONS},
                  "chaos-reference", play_reference)
    return {key: values[:generations] for key, values in full.items()}


def play_reference() -> dict[str, list]:
    """CONFIG's first ``REFERENCE_GENERATIONS`` in-process, computed now (bench/bench_chaos.py
    times it)."""
    return in_process(CONFIG, REFERENCE_GENERATIONS)
