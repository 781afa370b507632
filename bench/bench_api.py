"""API figures: ingest 10,000 generations of N=1000, then time the reads a dashboard makes.

Times are the app's own (its ``Server-Timing`` header: from the request to the first byte of
the answer), median of several calls, on a SQLite file and on Postgres.
Usage: python bench/bench_api.py [generations] [population]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from backend import crud
from backend.main import create_app
from backend.models import Run
from backend.settings import Settings
from harness.databases import postgres_database
from worker.evolution.genome import Genome
from worker.evolution.reports import FitnessSummary, GenerationReport

from _markdown import table, write_section

REPEATS = 7
COMPARE_RUNS = 20
LIST_RUNS = 1000
GOALS = {"downsampled": 100.0, "compare": 500.0}


def synthetic_report(index: int, population: int, rng: np.random.Generator,
                     frames: int) -> GenerationReport:
    fitness = rng.normal(100 + index * 0.01, 20, population).tolist()
    genome = Genome(1)
    return GenerationReport(
        generation=index, algorithm="ga", encoding="direct", population_size=population,
        fitness=fitness, summary=FitnessSummary.of(fitness), elite=genome.to_dict(),
        elite_index=0, elite_validation_mean=float(np.max(fitness)), elite_validation_std=1.0,
        elite_validation_returns=[1.0] * 30, validation_seeds=list(range(30)), candidates=[],
        frames_evaluation=frames, frames_validation=frames // 10,
        frames_generation=frames + frames // 10, frames_total=(index + 1) * (frames + frames // 10),
        episodes_generation=population + 330, evaluation_wall_s=1.0, validation_wall_s=0.1,
        decode_wall_s=0.01, genome_size=4610, policy_params=4610, done=False)


def store_synthetic(session, run_id: int, report: GenerationReport) -> None:
    """Store a synthetic generation the way a gather does (``crud.advance_run``), with a
    minimal state: production also writes the population's state, which this leaves out."""
    if report.generation == 0:
        crud.init_state(session, run_id, {"generation": 0, "phase": "validate"})
    assert crud.advance_run(session, run_id, report.generation, "validate",
                            {"generation": report.generation + 1, "phase": "validate"},
                            report)


def server_ms(client: TestClient, method: str, path: str, **kwargs) -> float:
    times = []
    for _ in range(REPEATS):
        response = client.request(method, path, **kwargs)
        assert response.status_code == 200, response.text
        times.append(float(response.headers["server-timing"].split("dur=")[1]))
    return statistics.median(times)


def run_backend(url: str, generations: int, population: int) -> list[list[str]]:
    app = create_app(Settings(database_url=url))
    rows = []
    with TestClient(app) as client:
        rng = np.random.default_rng(0)
        run_ids = [client.post("/api/v1/runs", json={"group": f"g{i % 2}",
                                                     "config": {"seed": i}}).json()["id"]
                   for i in range(COMPARE_RUNS)]
        start = time.perf_counter()
        with app.state.sessions() as session:
            for g in range(generations):
                store_synthetic(session, run_ids[0],
                                synthetic_report(g, population, rng, 10_000))
        ingest_s = time.perf_counter() - start
        rows.append([f"ingest {generations:,} generations (N={population:,})",
                     f"{ingest_s * 1e3 / generations:.2f} ms each", "", ""])
        with app.state.sessions() as session:
            for run_id in run_ids[1:]:
                for g in range(100):
                    store_synthetic(session, run_id,
                                    synthetic_report(g, 16, rng, 10_000 + run_id))
            for i in range(LIST_RUNS - COMPARE_RUNS):
                session.add(crud.new_run(crud.resolve_config(None, {"seed": i}), f"x{i}",
                                          None, [], ""))
            session.commit()
            assert session.query(Run).count() == LIST_RUNS
        base = f"/api/v1/runs/{run_ids[0]}/generations"
        full = server_ms(client, "GET", base)
        down = server_ms(client, "GET", f"{base}?max_points=2000")
        compare = server_ms(client, "POST", "/api/v1/compare",
                            json={"runs": run_ids, "points": 200})
        listing = server_ms(client, "GET", "/api/v1/runs?limit=500")
        rows += [
            [f"GET generations, all {generations:,} rows", f"{full:.1f} ms", "", ""],
            ["GET generations, downsampled to ≤ 2,000 points", f"**{down:.1f} ms**",
             f"< {GOALS['downsampled']:.0f} ms", "yes" if down < GOALS["downsampled"] else "no"],
            [f"POST compare of {COMPARE_RUNS} runs (grid of 200)", f"**{compare:.1f} ms**",
             f"< {GOALS['compare']:.0f} ms", "yes" if compare < GOALS["compare"] else "no"],
            [f"GET run list, 500 of {LIST_RUNS:,} runs", f"{listing:.1f} ms", "", ""],
        ]
    app.state.engine.dispose()
    return rows


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    population = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
    body = ""
    with tempfile.TemporaryDirectory() as tmp:
        sqlite = run_backend(f"sqlite:///{Path(tmp) / 'bench.db'}", generations, population)
    with postgres_database() as url:
        postgres = run_backend(url, generations, population)
    for name, rows in (("SQLite (file, WAL)", sqlite), ("PostgreSQL 15, local", postgres)):
        body += f"**{name}**\n\n" + table(["operation", "server time (median)", "goal",
                                            "met"], rows) + "\n\n"
    body += (f"Median of {REPEATS} calls each, timed by the app itself (`Server-Timing`). "
             "Ingest goes through `crud.advance_run`, as a gather does (one transaction per "
             "generation), including the fitness array and the elite, with a minimal state.")
    write_section("api", "REST API: ingest and reads", body)


if __name__ == "__main__":
    main()
