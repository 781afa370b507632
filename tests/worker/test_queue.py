"""Runs through the real queue: API + Redis + worker processes, against the in-process loop."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings
from tests.worker.factories import redis_server, start_worker, stop, wait_for
from worker.evolution import loop
from worker.evolution.config import RunConfig

CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 24, "truncation": 5,
          "elite_candidates": 4, "validation_episodes": 6, "max_generations": 5,
          "chunk_size": 6, "seed": 7}


@pytest.fixture
def system(tmp_path):
    """Redis, the API (test client) and a database file, with workers added by the test."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    workers = []
    with redis_server(tmp_path) as redis_url:
        app = create_app(Settings(database_url=database_url, redis_url=redis_url))
        with TestClient(app) as client:
            def add_worker(name: str):
                workers.append(start_worker(redis_url, database_url, name))
                return workers[-1]

            yield client, add_worker, redis_url
        for process in workers:
            stop(process)


def _finished(client, run_id: int):
    run = client.get(f"/api/v1/runs/{run_id}").json()
    return run if run["status"] in ("completed", "failed", "cancelled") else None


def _reference(config: dict):
    return [r for r in loop.run(RunConfig.model_validate(config)) if r.kind == "generation"]


def _stored(client, run_id: int):
    items = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,fitness,"
                       "elite_validation_mean,frames_total").json()["items"]
    elites = [client.get(f"/api/v1/runs/{run_id}/elites/{g['index']}").json()["genome"]
              for g in items]
    return items, elites


def test_run_through_two_workers_equals_the_in_process_evolution(system):
    client, add_worker, _ = system
    add_worker("w1")
    add_worker("w2")
    run_id = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
    run = wait_for(lambda: _finished(client, run_id))
    assert run["status"] == "completed", run["error"]
    items, elites = _stored(client, run_id)
    reference = _reference(client.get(f"/api/v1/runs/{run_id}").json()["config"])
    assert [g["fitness"] for g in items] == [r.fitness for r in reference]
    assert elites == [r.elite for r in reference]
    assert [g["frames_total"] for g in items] == [r.frames_total for r in reference]
