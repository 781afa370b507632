"""The job functions called in this process, against a real Redis and a SQLite file."""

from __future__ import annotations

from fastapi.testclient import TestClient
from redis import Redis

from backend import crud
from backend.main import create_app
from backend.settings import Settings
from tests.worker.factories import redis_server
from worker import tasks
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator
from worker.evolution.ga import DeepGA

CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 2,
          "elite_candidates": 2, "validation_episodes": 2, "max_generations": 2,
          "chunk_size": 4}


def _first_chunk(ctx, run_id: int) -> list:
    tasks.start_run(run_id)
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0) == "stored"
    with ctx.sessions() as session:
        return crud.stored_chunks(session, run_id, 0, "evaluate")[0].returns


def _expected_first_chunk(config: dict) -> list:
    """The same chunk evaluated by the engine alone: what any worker must store."""
    run_config = RunConfig.model_validate(config)
    algorithm = DeepGA(run_config)
    part = algorithm.ask(algorithm.init()).chunks(run_config.chunk_size)[0]
    return Evaluator(run_config).evaluate(part.genomes, part.seeds).returns


def test_a_new_run_reusing_a_deleted_runs_id_is_not_served_the_old_runs_phase(tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        app = create_app(Settings(database_url=database_url))  # no queue: the test runs jobs
        with TestClient(app) as client:
            ctx = tasks.configure(Settings(database_url=database_url, redis_url=redis_url),
                                  Redis.from_url(redis_url))
            old = client.post("/api/v1/runs", json={"config": {**CONFIG, "seed": 1}}).json()
            old_returns = _first_chunk(ctx, old["id"])  # the worker now holds its phase
            assert client.delete(f"/api/v1/runs/{old['id']}").status_code == 204
            new = client.post("/api/v1/runs", json={"config": {**CONFIG, "seed": 2}}).json()
            assert new["id"] == old["id"]  # SQLite hands the id out again
            new_returns = _first_chunk(ctx, new["id"])
    assert new_returns == _expected_first_chunk(new["config"]) != old_returns
