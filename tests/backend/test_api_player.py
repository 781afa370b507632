"""An API that plays replays itself (no queue) and dies: its replays are played again when an
API starts on its host (backend/api_player.py)."""

from __future__ import annotations

import signal
import subprocess
from datetime import UTC, datetime, timedelta

import httpx
from sqlalchemy import create_engine, text, update

from backend import api_player, crud
from backend.models import Replay
from backend.schemas import ReplayCreate
from backend.settings import Settings
from harness.processes import free_port, start_api, stop, wait_for, wait_healthy
from tests.backend.factories import dead_api_player, evolve_into, make_client, tiny_config

SEEDS = 20


def test_an_api_process_is_known_dead_only_when_its_pid_is_free_or_reused():
    """Judged only on its own machine and pid namespace: a process this one cannot see
    (another machine or container of the same hostname) is never taken for dead, so a live
    player never loses its replay."""
    me = api_player.name()
    assert not api_player.known_dead(me)
    assert api_player.known_dead(dead_api_player())
    machine, pid, started = me.rsplit(":", 2)
    assert api_player.known_dead(f"{machine}:{pid}:{int(started) - 1}")  # our pid, reused
    sleeper = subprocess.Popen(["sleep", "60"])
    try:
        alive = api_player.name(sleeper.pid)
        assert not api_player.known_dead(alive)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert api_player.known_dead(alive)
    elsewhere = dead_api_player().replace(machine.split(":")[2], "another-boot")
    for unjudged in (elsewhere, f"{machine}:x:y", machine, me.removeprefix(api_player.PREFIX),
                     "w-1-4242-9f3a1c"):
        assert not api_player.known_dead(unjudged), unjudged


def test_a_replay_whose_api_is_killed_is_played_again_when_an_api_starts_and_matches_one_unharmed(
        tmp_path):
    """A server without a queue plays a replay in its own thread pool; killed mid-replay, the
    replay stayed running for ever. The next API on the host plays it again.

    Over 60 s on a loaded machine: two API processes started one after the other (each a
    Python start with the engine), and a replay played twice, once to be killed mid-way."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    # Pendulum's 200-step episodes one at a time: seconds of play, time to freeze it there.
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config(
            env={"id": "Pendulum-v1"}, eval_slots=1, max_generations=1)}).json()["id"]
        evolve_into(client.app.state.sessions, run_id)
    request = {"run_id": run_id, "seeds": list(range(SEEDS))}
    port = free_port()
    base = f"http://127.0.0.1:{port}/api/v1"

    def serve(log: str):
        api = start_api(database_url, port, log=tmp_path / log)
        wait_healthy(base)
        return api

    def replay(replay_id: int) -> dict:
        return httpx.get(f"{base}/replays/{replay_id}", timeout=10).json()

    victim = serve("api-1.log")
    try:
        replay_id = httpx.post(f"{base}/replays", json=request, timeout=30).json()["id"]
        wait_for(lambda: replay(replay_id)["status"] == "running", every=0.02,
                 what="the API playing the replay itself")
        victim.send_signal(signal.SIGSTOP)  # frozen where it plays, then killed there
        with create_engine(database_url).connect() as connection:
            assert connection.execute(text("SELECT status FROM replays WHERE id = :id"), {
                "id": replay_id}).scalar_one() == "running", "it ended before the kill"
        victim.send_signal(signal.SIGKILL)
        victim.wait()
    finally:
        stop(victim)
    api = serve("api-2.log")
    try:
        played = wait_for(lambda: (r := replay(replay_id))["status"] in ("completed", "failed")
                          and r, what=f"replay {replay_id}, killed with its API, played again")
        again_id = httpx.post(f"{base}/replays", json=request, timeout=30).json()["id"]
        again = wait_for(lambda: (r := replay(again_id))["status"] in ("completed", "failed")
                         and r)
    finally:
        stop(api)
    assert played["status"] == "completed", played["error"]
    assert len(played["returns"]) == SEEDS
    assert (played["returns"], played["frames"]) == (again["returns"], again["frames"])
    assert "died while it played it; played again" in (tmp_path / "api-2.log").read_text()


def test_a_replay_left_queued_without_a_queue_is_played_when_an_api_starts(tmp_path):
    """An API killed after it accepted a replay but before it began playing it left the
    replay queued, and without a queue nothing else ever plays one."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        evolve_into(client.app.state.sessions, run_id)
        with client.app.state.sessions() as session:
            left = crud.create_replay(session, ReplayCreate(run_id=run_id, episodes=2),
                                      client.app.state.settings, lambda *_: None).id
            fresh = crud.create_replay(session, ReplayCreate(run_id=run_id, episodes=2),
                                       client.app.state.settings, lambda *_: None).id
            session.execute(update(Replay).where(Replay.id == left).values(
                created_at=datetime.now(UTC) - timedelta(seconds=api_player.QUEUED_GRACE_S)))
            session.commit()
    with make_client(database_url) as client:
        played = wait_for(lambda: (r := client.get(f"/api/v1/replays/{left}").json())[
            "status"] in ("completed", "failed") and r, what=f"replay {left} played at start")
        waiting = client.get(f"/api/v1/replays/{fresh}").json()
    assert played["status"] == "completed" and played["matches_recorded"] is True
    assert waiting["status"] == "queued"  # within the grace: its own API may yet play it


def test_a_rescue_that_fails_is_logged_and_the_api_starts_anyway(caplog):
    def sessions():
        raise RuntimeError("the database is away")

    assert api_player.rescue_dead_apis(sessions, Settings()) == []
    assert "not rescued: RuntimeError: the database is away" in caplog.text
