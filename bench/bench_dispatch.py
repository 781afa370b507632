"""Dispatch at scale: one generation of many small chunk jobs through the real queue.

A run of N = 10,000 individuals in chunks of 8 (1,250 chunk jobs) on CartPole capped at one
step, so that playing costs little and what is measured is mostly the queue: ``hne serve``,
two ``hne worker`` processes, a private redis-server and Postgres. From RQ's own records of
generation 0's evaluate jobs: how fast they were enqueued, taken and finished (a chunk job
finishes once its result is committed), and the gather's cost (its wait to be started after
the last chunk, which enqueues it, and its own run). Against it, the same chunk's play alone
in-process: what two workers could persist if the queue and the database cost nothing. Then
the Frostbite preset's shape (N = 1,000, chunks of 50): a generation's fixed overhead, its wall
time less its chunks' play, against a Frostbite generation's play at the speed measured here.

What py-spy found on a worker at N = 10,000, and what each fix removed (3 chunk jobs/s
persisted before them, ~50 after; docs/BENCHMARKS.md): every job cut the whole task into its
1,250 chunks to take one (``EvaluationTask.chunk`` now cuts one); RQ checked the gather's 1,250
dependencies each time one finished (the last chunk's job now enqueues the gather); the
reconciler asked each of 1,250 jobs alone and re-enqueued chunks stored while it looked
(``job_liveness.live_many``, and a second read of what is stored); and Postgres detoasted and
parsed the 10,000-genome state's JSON for every job's ``run_phase`` and every store's fence, 8
ms a time (migration 0018 keeps the generation and phase in columns).

Usage: python bench/bench_dispatch.py
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from redis import Redis
from rq.job import Job

from harness.databases import postgres_database
from harness.processes import (
    free_port,
    redis_server,
    start_api,
    start_worker,
    stop,
    wait_for,
    wait_healthy,
)
from worker.reconciling import job_id

from _markdown import table, write_section

WORKERS = 2
JOBS_GOAL = 500.0  # chunk jobs persisted per second (issue 35)
OVERHEAD_GOAL = 0.02  # of a Frostbite generation's play, at the preset's N = 1,000


def config(population: int, chunk: int) -> dict:
    return {"env": {"id": "CartPole-v1", "max_episode_frames": 1}, "population_size": population,
            "chunk_size": chunk, "episodes_per_individual": 1, "max_generations": 1,
            "test_episodes": 2, "eval_slots": 1, "seed": 35}


def one_generation(population: int, chunk: int) -> dict[str, float]:
    """Generation 0's evaluate phase of a fresh run, from RQ's job records."""
    with tempfile.TemporaryDirectory() as tmp, postgres_database() as database_url, \
            redis_server(Path(tmp)) as redis_url:
        port = free_port()
        base = f"http://127.0.0.1:{port}/api/v1"
        api = start_api(database_url, port, redis_url, log=Path(tmp) / "api.log")
        workers = [start_worker(redis_url, database_url, f"dispatch-{k}",
                                log=Path(tmp) / f"w{k}.log") for k in range(WORKERS)]
        try:
            wait_healthy(base)
            run_id = httpx.post(f"{base}/runs", json={"config": config(population, chunk)},
                                timeout=60).json()["id"]
            wait_for(lambda: httpx.get(f"{base}/runs/{run_id}", timeout=30).json()["status"]
                     in ("completed", "failed"), timeout=3600, every=0.5,
                     what="the dispatch run to end")
            connection = Redis.from_url(redis_url)
            n = -(-population // chunk)
            jobs = [j for j in Job.fetch_many(
                [job_id(run_id, 0, "evaluate", f"chunk{k}") for k in range(n)],
                connection=connection) if j is not None]
            gather = Job.fetch(job_id(run_id, 0, "evaluate", "gather"), connection=connection)
        finally:
            for process in [*workers, api]:
                stop(process)
    assert len(jobs) == n, f"{len(jobs)} of {n} chunk jobs still on record"
    enqueued = sorted(j.enqueued_at.timestamp() for j in jobs)
    started = sorted(j.started_at.timestamp() for j in jobs)
    ended = sorted(j.ended_at.timestamp() for j in jobs)
    play = sum(j.ended_at.timestamp() - j.started_at.timestamp() for j in jobs)
    wall = gather.ended_at.timestamp() - enqueued[0]
    return {"jobs": n, "enqueue_s": enqueued[-1] - enqueued[0],
            "enqueued_per_s": n / max(enqueued[-1] - enqueued[0], 1e-9),
            "started_per_s": n / max(started[-1] - started[0], 1e-9),
            "persisted_per_s": n / (ended[-1] - enqueued[0]),
            "job_median_ms": 1000 * statistics.median(
                j.ended_at.timestamp() - j.started_at.timestamp() for j in jobs),
            "release_s": gather.started_at.timestamp() - ended[-1],
            "gather_s": gather.ended_at.timestamp() - gather.started_at.timestamp(),
            "wall_s": wall, "overhead_s": wall - play / WORKERS}


def chunk_play_ms(repeats: int = 60) -> float:
    """One chunk's play alone, in this process (the median of ``repeats``): 8 new genomes of
    the large shape's config, decoded and played for their one step. What a worker cannot do
    without, however fast the queue: the baseline the persisted rate is read against."""
    from worker.evolution.config import RunConfig
    from worker.evolution.evaluation import Evaluator
    from worker.evolution.genome import Genome

    evaluator = Evaluator(RunConfig.model_validate(config(10_000, 8)))
    times = []
    for r in range(repeats + 1):
        genomes = [Genome(init_seed=7000 + 8 * r + k) for k in range(8)]
        start = time.perf_counter()
        evaluator.evaluate(genomes, [[k] for k in range(8)])
        times.append(time.perf_counter() - start)
    return 1000 * statistics.median(times[1:])  # the first builds the envs


def rq_floor_per_s(jobs: int = 2000) -> float:
    """RQ alone: ``jobs`` jobs that do nothing (``builtins.abs``) through ``WORKERS`` plain
    ``rq worker --burst`` SimpleWorkers on a private redis-server, from the jobs' own stamps
    (first started to last ended). The queue's floor on this machine, with no database and no
    play: no chunk job of the lab can be persisted faster."""
    from rq import Queue

    with tempfile.TemporaryDirectory() as tmp, redis_server(Path(tmp)) as redis_url:
        connection = Redis.from_url(redis_url)
        queue = Queue("floor", connection=connection)
        made = [queue.enqueue_call("builtins.abs", args=(-k,), result_ttl=600)
                for k in range(jobs)]
        floor_workers = [subprocess.Popen([str(Path(sys.executable).parent / "rq"), "worker",
                                     "--burst", "-w", "rq.worker.SimpleWorker", "--url",
                                     redis_url, "floor"], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL) for _ in range(WORKERS)]
        for process in floor_workers:
            process.wait(timeout=600)
        done = [j for j in Job.fetch_many([j.id for j in made], connection=connection) if j]
    assert len(done) == jobs and all(j.ended_at for j in done), "not every no-op job ran"
    first = min(j.started_at.timestamp() for j in done)
    return jobs / (max(j.ended_at.timestamp() for j in done) - first)


def frostbite_generation_s() -> tuple[float, float]:
    """A Frostbite preset generation's play on WORKERS workers, estimated from 8 episodes of
    random initial genomes played here in-process: (seconds, frames per second)."""
    from worker.evolution.evaluation import Evaluator
    from worker.evolution.genome import Genome
    from worker.evolution.presets import get_preset

    preset = get_preset("frostbite-paper-dne").config
    evaluator = Evaluator(preset)
    genomes = [Genome(init_seed=1000 + k) for k in range(8)]
    start = time.perf_counter()
    result = evaluator.evaluate(genomes, [[k] for k in range(8)])
    seconds = time.perf_counter() - start
    per_episode = result.frames / 8
    fps = result.frames / seconds
    episodes = preset.population_size * preset.episodes_per_individual
    return episodes * per_episode / fps / WORKERS, fps


def main() -> None:
    large = one_generation(10_000, 8)
    preset = one_generation(1_000, 50)
    frostbite_s, fps = frostbite_generation_s()
    play_ms = chunk_play_ms()
    bound = WORKERS * 1000 / play_ms
    floor = rq_floor_per_s()
    rows = []
    for name, found in (("N = 10,000, chunks of 8", large), ("N = 1,000, chunks of 50", preset)):
        rows.append([name, found["jobs"], f"{found['enqueued_per_s']:.0f}",
                     f"{found['started_per_s']:.0f}", f"**{found['persisted_per_s']:.0f}**",
                     f"{found['job_median_ms']:.0f}", f"{found['release_s']:.2f}",
                     f"{found['gather_s']:.2f}", f"{found['wall_s']:.1f}",
                     f"{found['overhead_s']:.1f}"])
    body = table(["generation 0, evaluate phase", "chunk jobs", "enqueued /s", "started /s",
                  "persisted /s", "median job ms", "gather released after last chunk (s)",
                  "gather (s)", "phase wall (s)", "overhead (s)"], rows)
    met = large["persisted_per_s"] >= JOBS_GOAL
    share = preset["overhead_s"] / frostbite_s
    body += (
        f"\n\n**Chunk jobs persisted per second at N = 10,000: {large['persisted_per_s']:.0f}** "
        f"(goal ≥ {JOBS_GOAL:.0f}: {'met' if met else 'not met'}). A chunk's play alone, "
        f"in-process, takes {play_ms:.1f} ms (median of 60: 8 new genomes decoded and played "
        f"one step), so {WORKERS} workers doing nothing but play would persist at most "
        f"{bound:.0f} chunk jobs/s: the queue and the database get the rest of each job "
        f"({1000 * WORKERS / large['persisted_per_s'] - play_ms:.0f} ms a job here), and the "
        f"goal is {JOBS_GOAL / bound:.1f}× what play alone allows on {WORKERS} workers. "
        f"RQ alone, {WORKERS} plain SimpleWorkers running jobs that do nothing, finishes "
        f"{floor:.0f} jobs/s here: the queue's own floor, with no database and no play. "
        "**A generation's fixed "
        f"overhead at the Frostbite preset's shape: {preset['overhead_s']:.1f} s, "
        f"{100 * share:.2f}% of its play** (goal < {100 * OVERHEAD_GOAL:.0f}%: "
        f"{'met' if share < OVERHEAD_GOAL else 'not met'}); that play is estimated as "
        f"1,000 episodes at the mean length and speed of 8 random Frostbite genomes played "
        f"here in-process ({fps:,.0f} frames/s, one worker), over {WORKERS} workers: "
        f"{frostbite_s:,.0f} s. Overhead is the phase's wall time (first chunk enqueued to the "
        f"gather's end) less its chunks' job time over {WORKERS} workers. CartPole capped at "
        f"one step, {WORKERS} `hne worker` processes, `hne serve`, Postgres and a private "
        "redis-server on this machine; rates from RQ's enqueued/started/ended stamps of the "
        "phase's chunk jobs (a chunk job ends once its result is committed).")
    write_section("dispatch", "Dispatch at scale: 1,250 chunk jobs in one generation", body)


if __name__ == "__main__":
    main()
