"""worker/chunk_progress.py and GET /runs/{id}/progress: how far the phase playing now is."""

from __future__ import annotations

import json
import time

import pytest
from fastapi.testclient import TestClient
from redis import Redis

from backend.main import create_app
from backend.queue import chunks_playing, progress_key
from backend.settings import Settings
from harness.processes import redis_server
from tests.factories import make_config, make_genome
from worker import chunk_progress, tasks
from worker.evolution import evaluation
from worker.evolution.evaluation import EvaluationProgress, Evaluator

CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 2,
          "elite_candidates": 2, "validation_episodes": 2, "max_generations": 2,
          "chunk_size": 4}


def test_progress_joins_stored_chunks_and_what_workers_playing_the_others_said(tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        connection = Redis.from_url(redis_url)
        app = create_app(Settings(database_url=database_url, redis_url=redis_url))
        with TestClient(app) as client:
            tasks.configure(Settings(database_url=database_url, redis_url=redis_url),
                            connection)
            run = client.post("/api/v1/runs", json={"config": CONFIG}).json()
            url = f"/api/v1/runs/{run['id']}/progress"
            assert client.get(url).json()["phase"] is None  # queued, not started: no phase
            tasks.start_run(run["id"])
            assert tasks.evaluate_chunk(run["id"], 0, "evaluate", 0) == "stored"
            stored = client.get(url).json()
            assert (stored["generation"], stored["phase"], stored["chunks_stored"],
                    stored["episodes_done"], stored["playing"]) == (0, "evaluate", 1, 4, [])
            # Chunk 1, as the worker playing it reports it halfway.
            report = chunk_progress.reporter(connection, run["id"], 0, "evaluate", 1,
                                             chunks=2, phase_episodes=8, worker="w-1")
            report(EvaluationProgress(episodes_done=3, episodes=4, frames=300, wall_s=0.5))
            report(EvaluationProgress(episodes_done=4, episodes=4, frames=400, wall_s=0.6))
            now = client.get(url).json()  # the second report came too soon: not written
            assert (now["chunks"], now["episodes"], now["episodes_done"]) == (2, 8, 4 + 3)
            assert now["frames"] == stored["frames"] + 300 and now["frames_per_s"] == 600.0
            # 1 episode to go, at the frames per finished episode so far, at 600 frames/s.
            assert now["phase_eta_s"] == pytest.approx(1 * (now["frames"] / 7) / 600.0)
            assert now["run_eta_s"] > now["phase_eta_s"]  # generation 1 is still to come
            assert now["playing"] == [{"chunk": 1, "worker": "w-1", "episodes_done": 3,
                                       "episodes": 4, "frames": 300, "frames_per_s": 600.0}]
            chunk_progress.clear(connection, run["id"], 0, "evaluate", 1)
            assert client.get(url).json()["playing"] == []
            assert client.get("/api/v1/runs/999/progress").status_code == 404


def test_a_killed_workers_last_word_is_ignored_once_stale(tmp_path):
    with redis_server(tmp_path) as redis_url:
        connection = Redis.from_url(redis_url)
        old = {"generation": 0, "phase": "evaluate", "chunk": 0, "at": time.time() - 60}
        connection.hset(progress_key(5), "0:evaluate:0", json.dumps(old))
        settings = Settings(database_url="sqlite://", redis_url=redis_url)
        assert chunks_playing(settings, 5) == []
        assert chunks_playing(Settings(database_url="sqlite://"), 5) == []  # no queue


def test_an_evaluation_reports_its_finished_episodes_and_frames_as_it_plays(monkeypatch):
    monkeypatch.setattr(evaluation, "STOP_CHECK_S", 0.0)  # report at every step
    heard: list[EvaluationProgress] = []
    genomes = [make_genome(i, mutations=1) for i in range(6)]
    result = Evaluator(make_config(eval_slots=4)).evaluate(
        genomes, [[i, i + 10] for i in range(6)], on_progress=heard.append)
    done = [p.episodes_done for p in heard]
    assert done == sorted(done) and done[0] >= 0 and done[-1] < 12
    assert {p.episodes for p in heard} == {12}
    assert heard[-1].frames < result.frames and heard[-1].frames_per_s > 0
