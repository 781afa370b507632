"""The queue's cost and its scaling: one CPU-bound CartPole run in-process, through the queue
with 1 worker, and with 2 workers (each worker one process, one torch thread).

Usage: python bench/bench_queue.py [generations]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import tempfile
import time
from pathlib import Path

import torch
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings
from tests.worker.factories import redis_server, start_worker, stop, wait_for
from worker.evolution import loop
from worker.evolution.config import RunConfig

from _markdown import table, write_section

SPEEDUP_GOAL = 1.7
OVERHEAD_GOAL = 1.15


def config_for(generations: int, seed: int) -> dict:
    # 8 evaluation chunks of 64 and 8 validation chunks of 2 candidates (C=15 + the elite).
    return {"env": {"id": "CartPole-v1"}, "population_size": 512, "truncation": 10,
            "elite_candidates": 15, "validation_episodes": 30, "max_generations": generations,
            "chunk_size": 64, "validation_chunk_size": 2, "eval_slots": 64, "sigma": 0.05,
            "seed": seed}


def in_process(config: dict) -> float:
    torch.set_num_threads(1)
    start = time.perf_counter()
    for _ in loop.run(RunConfig.model_validate(config)):
        pass
    return time.perf_counter() - start


def through_queue(config: dict, workers: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        database_url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        with redis_server(Path(tmp)) as redis_url:
            app = create_app(Settings(database_url=database_url, redis_url=redis_url))
            processes = [start_worker(redis_url, database_url, f"bench-{i}")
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
            finally:
                for process in processes:
                    stop(process)
    return wall


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    config = config_for(generations, seed=3)
    local = in_process(config)
    one = through_queue(config, 1)
    two = through_queue(config, 2)
    rows = [
        ["in-process loop (`hne evolve`)", f"{local:.1f}", "1.00×", "", ""],
        ["queue, 1 worker", f"{one:.1f}", f"**{one / local:.2f}×** of in-process",
         f"≤ {OVERHEAD_GOAL}×", "yes" if one / local <= OVERHEAD_GOAL else "no"],
        ["queue, 2 workers", f"{two:.1f}", f"**{one / two:.2f}×** speed-up over 1 worker",
         f"≥ {SPEEDUP_GOAL}×", "yes" if one / two >= SPEEDUP_GOAL else "no"],
    ]
    body = table(["how", "wall s (whole run)", "ratio", "goal", "met"], rows)
    body += (f"\n\nOne CartPole-v1 GA run, N = 512, {generations} generations, population "
             "chunks of 64 and validation chunks of 2 candidates (8 + 8 jobs a generation, plus "
             "the two gathering jobs), "
             "E = 30, C = 15; SQLite database, a private redis-server; workers started and "
             "registered before the run is submitted. Wall time from the POST to the run's "
             "`completed` status.")
    write_section("queue", "Job queue: overhead and 1 → 2 worker speed-up", body)


if __name__ == "__main__":
    main()
