"""Factories for backend tests: an app on a given database, and runs with real results."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import psycopg
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings
from worker.evolution import loop
from worker.evolution.config import RunConfig
from worker.evolution.reports import GenerationReport

POSTGRES_ADMIN = "postgresql://root@127.0.0.1:5432/test"


@contextmanager
def postgres_database() -> Iterator[str]:
    """A fresh, empty Postgres database for one test session, dropped afterwards."""
    name = f"hne_test_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(POSTGRES_ADMIN, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://root@127.0.0.1:5432/{name}"
    finally:
        with psycopg.connect(POSTGRES_ADMIN, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def make_settings(database_url: str, **overrides) -> Settings:
    return Settings(database_url=database_url, **overrides)


@contextmanager
def make_client(database_url: str, **overrides) -> Iterator[TestClient]:
    """The real app (migrations run on start) behind a test client."""
    app = create_app(make_settings(database_url, **overrides))
    with TestClient(app) as client:
        yield client


def tiny_config(**overrides) -> dict:
    """Overrides for a CartPole run that evolves in well under a second."""
    base = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 3,
            "elite_candidates": 2, "validation_episodes": 3, "max_generations": 3,
            "seed": 1}
    base.update(overrides)
    return base


def evolve_reports(config: dict) -> list[GenerationReport]:
    """Real generation reports of the engine for a config (as a worker would store them)."""
    return [r for r in loop.run(RunConfig.model_validate(config))
            if isinstance(r, GenerationReport)]


def ingest(client: TestClient, run_id: int, reports: list[GenerationReport]) -> None:
    """Store reports the way the queue's gather job will: through the crud layer."""
    from backend import crud

    with client.app.state.sessions() as session:
        for report in reports:
            crud.record_generation(session, run_id, report, numerics={"torch": "test"})
