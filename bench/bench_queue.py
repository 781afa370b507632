"""The queue's cost and its scaling: one CPU-bound CartPole run in-process, through the queue
with 1 worker, and with 2 workers (each worker one process, one torch thread).

Usage: python bench/bench_queue.py [generations] [repeats]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import multiprocessing
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings
from harness.processes import redis_server, start_worker, stop, wait_for
from worker.evolution import loop
from worker.evolution.config import RunConfig

from _markdown import table, write_section

SPEEDUP_GOAL = 1.7
OVERHEAD_GOAL = 1.15
SPIN_ITERATIONS = 20_000_000


def config_for(generations: int, seed: int) -> dict:
    # 8 evaluation chunks of 64 and 8 validation chunks of 2 candidates (C=15 + the elite).
    return {"env": {"id": "CartPole-v1"}, "population_size": 512, "truncation": 10,
            "elite_candidates": 15, "validation_episodes": 30, "max_generations": generations,
            "chunk_size": 64, "validation_chunk_size": 2, "eval_slots": 64, "sigma": 0.05,
            "seed": seed}


def _spin(_: int = 0) -> float:
    start = time.perf_counter()
    total = 0
    for i in range(SPIN_ITERATIONS):
        total += i
    return time.perf_counter() - start


def parallel_capacity() -> float:
    """What two processes get from this machine's two cores right now: 2 × (one process's time
    for a CPU-bound loop) ÷ (the time for two such loops side by side). 2.0 on idle dedicated
    cores; lower when the host shares them. The ceiling of the 1 → 2 worker speed-up."""
    alone = min(_spin() for _ in range(2))
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [0, 0])  # start both first
        together = max(pool.map(_spin, [0, 0]))
    return 2 * alone / together


def in_process(config: dict) -> tuple[float, float]:
    """Wall time of the run, and the part of it spent evaluating (chunk walls summed)."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    compute = 0.0
    for report in loop.run(RunConfig.model_validate(config)):
        if report.kind == "generation":
            compute += report.evaluation_wall_s + report.validation_wall_s
    return time.perf_counter() - start, compute


def through_queue(config: dict, workers: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        database_url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        with redis_server(Path(tmp)) as redis_url:
            app = create_app(Settings(database_url=database_url, redis_url=redis_url))
            processes = [start_worker(redis_url, database_url, f"bench-{i}",
                                      log=Path(tmp) / f"bench-{i}.log")
                         for i in range(workers)]
            try:
                with TestClient(app) as client:
                    wait_for(lambda: len([w for w in client.get("/api/v1/queue").json()
                                          ["workers"] if w["alive"]]) == workers)
                    start = time.perf_counter()
                    run_id = client.post("/api/v1/runs", json={"config": config}).json()["id"]
                    run = wait_for(lambda: (r := client.get(f"/api/v1/runs/{run_id}").json())
                                   ["status"] in ("completed", "failed") and r,
                                   timeout=1800, every=0.05)
                    wall = time.perf_counter() - start
                    assert run["status"] == "completed", run["error"]
                    items = client.get(f"/api/v1/runs/{run_id}/generations?fields="
                                       "evaluation_wall_s,validation_wall_s").json()["items"]
                    compute = sum(g["evaluation_wall_s"] + g["validation_wall_s"]
                                  for g in items)
            finally:
                for process in processes:
                    stop(process)
    return wall, compute


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    config = config_for(generations, seed=3)
    # Interleaved repeats, medians reported: these machines are shared, and a single pass was
    # seen to give anything from 1.12x to 1.44x for the same code.
    walls: dict[str, list[float]] = {"local": [], "one": [], "two": []}
    outside: dict[str, list[float]] = {"local": [], "one": []}  # wall time not evaluating
    capacity = [parallel_capacity()]
    for _ in range(repeats):
        for key, measure in (("local", lambda: in_process(config)),
                             ("one", lambda: through_queue(config, 1)),
                             ("two", lambda: through_queue(config, 2))):
            wall, compute = measure()
            walls[key].append(wall)
            if key in outside:
                outside[key].append(wall / compute)
    capacity.append(parallel_capacity())
    local, one, two = (statistics.median(walls[k]) for k in ("local", "one", "two"))
    overheads = sorted(o / i for o, i in zip(walls["one"], walls["local"], strict=True))
    speedups = sorted(o / t for o, t in zip(walls["one"], walls["two"], strict=True))

    def spread(values: list[float]) -> str:
        return ", ".join(f"{v:.1f}" for v in values)

    rows = [
        ["in-process loop (`hne evolve`)", f"{local:.1f}", spread(walls["local"]), "1.00×",
         "", ""],
        ["queue, 1 worker", f"{one:.1f}", spread(walls["one"]),
         f"**{one / local:.2f}×** of in-process (pairs: "
         f"{', '.join(f'{o:.2f}' for o in overheads)})",
         f"≤ {OVERHEAD_GOAL}×", "yes" if one / local <= OVERHEAD_GOAL else "no"],
        ["queue, 2 workers", f"{two:.1f}", spread(walls["two"]),
         f"**{one / two:.2f}×** speed-up over 1 worker (pairs: "
         f"{', '.join(f'{s:.2f}' for s in speedups)})",
         f"≥ {SPEEDUP_GOAL}×", "yes" if one / two >= SPEEDUP_GOAL else "no"],
    ]
    rows.append(["two CPU-bound processes vs one (the machine's ceiling)", "", "",
                 f"{capacity[0]:.2f}× / {capacity[1]:.2f}× (before / after the passes)",
                 "", ""])
    normalised = statistics.median(outside["one"]) / statistics.median(outside["local"])
    rows.append(["queue, 1 worker, work-normalised", "", "", f"**{normalised:.2f}×** (wall ÷ "
                 f"evaluation time: {statistics.median(outside['one']):.3f} vs "
                 f"{statistics.median(outside['local']):.3f} in-process)", f"≤ {OVERHEAD_GOAL}×",
                 "yes" if normalised <= OVERHEAD_GOAL else "no"])
    body = table(["how", "median wall s (whole run)", f"each of {repeats} passes", "ratio",
                  "goal", "met"], rows)
    body += (f"\n\nOne CartPole-v1 GA run, N = 512, {generations} generations, population "
             "chunks of 64 and validation chunks of 2 candidates (8 + 8 jobs a generation, plus "
             "the two gathering jobs), "
             "E = 30, C = 15; SQLite database, a private redis-server; workers started and "
             "registered before the run is submitted. Wall time from the POST to the run's "
             f"`completed` status. {repeats} passes, each pass in-process → 1 worker → 2 "
             "workers; the ratio is of the medians, the pairs are each pass's own ratio. The "
             "work-normalised row divides each run's wall time by the evaluation time measured "
             "inside that same run (the chunks' own clocks), then compares the queue with "
             "in-process: it is the plumbing's cost with the machine's speed of the moment "
             "divided out, since on these shared machines the same run was seen to take from "
             "10 s to 17 s.")
    write_section("queue", "Job queue: overhead and 1 → 2 worker speed-up", body)


if __name__ == "__main__":
    main()
