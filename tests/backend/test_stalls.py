"""A run that stores nothing for longer than its work should take is shown as stalled, with
the reason the queue gives; a run that is only slow (or just started) is not."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from backend import stalls
from tests.backend.factories import evolve_into, make_client, tiny_config

NOW = datetime(2026, 12, 13, 12, 0, tzinfo=UTC)
LIVE = {"available": True, "workers": [{"name": "w-1-ab", "alive": True, "current_job": None}]}


def _row(idle_s: float, slowest_s: float | None = None, status: str = "running") -> dict:
    return {"run_id": 7, "status": status, "last_progress_at": NOW - timedelta(seconds=idle_s),
            "slowest_phase_s": slowest_s}


def test_a_run_idle_past_three_times_its_slowest_phase_is_stalled():
    (quick,) = stalls.judge([_row(idle_s=50, slowest_s=20)], LIVE, NOW)
    (slow,) = stalls.judge([_row(idle_s=61, slowest_s=20)], LIVE, NOW)
    (long_phase,) = stalls.judge([_row(idle_s=200, slowest_s=100)], LIVE, NOW)
    assert not quick["stalled"] and quick["expected_within_s"] == 60
    assert slow["stalled"] and "no worker is on the run's jobs" in slow["reason"]
    assert not long_phase["stalled"] and long_phase["expected_within_s"] == 300


def test_the_reason_names_what_the_queue_shows():
    dead = {"available": True, "workers": [{"name": "w-1-ab", "alive": False,
                                            "current_job": "hne-7-3-evaluate-chunk0"}]}
    busy = {"available": True, "workers": [{"name": "w-2-cd", "alive": True,
                                            "current_job": "hne-7-3-evaluate-chunk1"}]}
    (no_worker,) = stalls.judge([_row(idle_s=90)], dead, NOW)
    (unreachable,) = stalls.judge([_row(idle_s=90)], {"available": False, "reason": "Redis: "
                                                      "refused", "workers": []}, NOW)
    (stuck,) = stalls.judge([_row(idle_s=400, slowest_s=30)], busy, NOW)
    assert "no live worker" in no_worker["reason"]
    assert "unreachable" in unreachable["reason"] and "refused" in unreachable["reason"]
    assert stuck["stalled"] and "hne-7-3-evaluate-chunk1" in stuck["reason"]


def test_a_bf16_run_with_no_live_worker_on_its_queue_says_which_worker_to_start():
    portable = {"available": True, "workers": [{"name": "w-1-ab", "alive": True,
                                                "current_job": None, "queues": ["hne"]}]}
    (waiting,) = stalls.judge([{**_row(idle_s=90), "numerics": "bf16"}], portable, NOW)
    (served,) = stalls.judge([{**_row(idle_s=90), "numerics": "fp32"}], portable, NOW)
    assert waiting["stalled"] and waiting["reason"] == (
        "no live worker reads the run's queue hne-bf16: start one (hne worker --numerics bf16)")
    assert "no worker is on the run's jobs" in served["reason"]


def test_an_unmeasured_first_chunk_in_progress_is_given_time_and_queued_runs_wait():
    busy = {"available": True, "workers": [{"name": "w-2-cd", "alive": True,
                                            "current_job": "hne-7-0-evaluate-chunk0"}]}
    (first_chunk,) = stalls.judge([_row(idle_s=600)], busy, NOW)
    (queued,) = stalls.judge([_row(idle_s=600, status="queued")], LIVE, NOW)
    assert not first_chunk["stalled"] and first_chunk["expected_within_s"] == 1800
    assert not queued["stalled"]


def test_the_queue_page_lists_active_runs_with_their_stall_state(database_url):
    from backend.models import Run

    with make_client(database_url) as client:
        done = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        evolve_into(client.app.state.sessions, done)
        running = client.post("/api/v1/runs", json={"config": tiny_config(seed=2)}).json()["id"]
        with client.app.state.sessions() as session:
            run = session.get(Run, running)
            run.status, run.started_at = "running", datetime.now(UTC) - timedelta(hours=1)
            session.commit()
            session.execute(Run.__table__.update().where(Run.id == running).values(
                updated_at=datetime.now(UTC) - timedelta(hours=1)))
            session.commit()
        body = client.get("/api/v1/queue").json()
    (entry,) = body["runs"]  # the completed run is not active
    assert entry["run_id"] == running and entry["stalled"] and entry["idle_s"] > 3500
    assert "queue is unreachable" in entry["reason"]  # this app has no Redis
