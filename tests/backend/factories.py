"""Factories for backend tests: an app on a given database, and runs with real results."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager

from fastapi.testclient import TestClient
from sqlalchemy.orm import Session, sessionmaker

from backend.main import create_app
from backend.settings import Settings
from worker.evolution import loop
from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator
from worker.evolution.reports import GenerationReport


def make_settings(database_url: str, **overrides) -> Settings:
    return Settings(database_url=database_url, **overrides)


@contextmanager
def make_client(database_url: str, **overrides) -> Iterator[TestClient]:
    """The real app (migrations run on start) behind a test client."""
    app = create_app(make_settings(database_url, **overrides))
    with TestClient(app) as client:
        yield client


def compared(client: TestClient, body: dict) -> dict:
    """POST /compare until its verdict is ready: the first call asks for the tests of the
    runs' elites at the budget, which a server without a queue plays after its response (the
    test client waits for that), so the second finds them landed. Fails naming the runs still
    pending, rather than waiting on."""
    answer: dict = {}
    for _ in range(2):
        response = client.post("/api/v1/compare", json=body)
        assert response.status_code == 200, response.json()
        answer = response.json()
        tables = ([answer["final_scores"]] if answer["final_scores"] is not None
                  else [e["final_scores"] for e in answer["by_environment"].values()])
        if all(t["ready"] for t in tables):
            return answer
    pending = sorted(run for t in tables for run in t["pending"])
    raise AssertionError(f"compare {body}: the tests of runs {pending} were still pending "
                         "after they had been played")


def tiny_config(**overrides) -> dict:
    """Overrides for a CartPole run that evolves in well under a second: episodes capped at
    100 steps (a learnt policy's 500-step episodes cost five times that and pin nothing an
    API test reads)."""
    base = {"env": {"id": "CartPole-v1", "max_episode_frames": 100}, "population_size": 8,
            "truncation": 3,
            "elite_candidates": 2, "validation_episodes": 3, "max_generations": 3,
            "seed": 1}
    base.update(overrides)
    return base


def evolve_reports(config: dict) -> list[GenerationReport]:
    """Real generation reports of the engine for a config (what the in-process loop yields)."""
    return [r for r in loop.run(RunConfig.model_validate(config))
            if isinstance(r, GenerationReport)]


def evolve_into(sessions: sessionmaker[Session], run_id: int, pace_s: float = 0.0,
                stored_checkpoints: bool = False) -> list[GenerationReport]:
    """Evolve a stored run to its end in this process, storing every phase through the path
    the queue's gather job takes (``worker.tasks.tell_and_store``); the reports it stored.

    ``pace_s``: a pause before each phase is stored, for tests of live streams;
    ``stored_checkpoints``: an ES run's vectors go to the database, as a worker's do."""
    from backend import crud
    from worker.evolution.loop import initial_state
    from worker.tasks import tell_and_store

    with sessions() as session:
        config = RunConfig.model_validate(crud.get_run(session, run_id).config)
    checkpoints = None
    if stored_checkpoints:
        from worker.checkpoint_store import StoredCheckpoints
        from worker.evolution.decoding import ParameterCache

        checkpoints = StoredCheckpoints(sessions, ParameterCache(1 << 28), run_id)
    algorithm = build_algorithm(config, checkpoints=checkpoints)
    evaluator = Evaluator(config, checkpoints=checkpoints)
    state, probe = initial_state(evaluator, config, checkpoints)
    with sessions() as session:
        crud.init_state(session, run_id, state.model_dump(mode="json"),
                        initial_policies=probe.model_dump(mode="json"))
    stored = []
    while not state.done:
        task = algorithm.ask(state)
        result = loop.evaluate_task(evaluator, task, config.chunk_size_for(task.phase))
        time.sleep(pace_s)
        new_state, report, advanced = tell_and_store(sessions, evaluator, run_id, algorithm,
                                                     state, task, result)
        assert advanced, f"run {run_id} was not in phase {state.phase} {state.generation}"
        if isinstance(report, GenerationReport):
            stored.append(report)
        state = new_state
    evaluator.close()
    return stored


def dead_api_player() -> str:
    """A replay player's name (``backend.api_player``) of an API process on this machine that
    is gone: a process started and reaped here."""
    from backend import api_player

    gone = subprocess.Popen(["sleep", "60"])
    player = api_player.name(gone.pid)
    gone.kill()
    gone.wait()
    return player
