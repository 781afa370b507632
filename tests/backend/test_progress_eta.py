"""GET /runs/{id}/progress's times to go, and a run's budget spent (issue 31: a Frostbite
generation said "18 / 1,000 episodes" for minutes and nothing said it would take hours)."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import select

from backend.models import Generation, Run, utcnow
from tests.backend.factories import evolve_into, make_client, tiny_config


def test_a_runs_time_to_go_is_its_latest_generations_pace_times_what_is_left(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config(
            max_generations=3)}).json()["id"]
        evolve_into(client.app.state.sessions, run_id)
        assert client.get(f"/api/v1/runs/{run_id}").json()["budget_done"] == 1.0
        # As if it had 10 generations to play, one every 10 s, the last 4 s ago, and the
        # next one's evaluation waiting for a worker.
        now = utcnow()
        with client.app.state.sessions() as session:
            run = session.get(Run, run_id)
            run.config = {**run.config, "max_generations": 10}
            run.status, run.state = "running", {**run.state, "generation": 3,
                                                "phase": "evaluate"}
            for g in session.scalars(select(Generation).where(Generation.run_id == run_id)):
                g.created_at = now - timedelta(seconds=4 + 10 * (2 - g.index))
            session.commit()
        progress = client.get(f"/api/v1/runs/{run_id}/progress").json()
        shown = client.get(f"/api/v1/runs/{run_id}").json()
    assert progress["phase_eta_s"] is None  # nothing playing: no pace inside the phase
    assert progress["run_eta_s"] == pytest.approx(7 * 10 - 4, abs=2)
    assert shown["budget_done"] == pytest.approx(3 / 10)


def test_a_frame_budget_ends_the_time_to_go_when_it_comes_first(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config(
            max_generations=3)}).json()["id"]
        evolve_into(client.app.state.sessions, run_id)
        now = utcnow()
        with client.app.state.sessions() as session:
            run = session.get(Run, run_id)
            frames = run.frames_total
            per_generation = frames / 3
            # 100 generations allowed, but frames for only one more (at its pace).
            run.config = {**run.config, "max_generations": 100,
                          "max_frames": round(frames + per_generation)}
            run.status, run.state = "running", {**run.state, "generation": 3,
                                                "phase": "evaluate"}
            for g in session.scalars(select(Generation).where(Generation.run_id == run_id)):
                g.created_at = now - timedelta(seconds=10 * (2 - g.index))
            session.commit()
        progress = client.get(f"/api/v1/runs/{run_id}/progress").json()
        shown = client.get(f"/api/v1/runs/{run_id}").json()
    assert progress["run_eta_s"] == pytest.approx(10, rel=0.35)  # one generation, not 97
    assert shown["budget_done"] == pytest.approx(frames / round(frames + per_generation))
