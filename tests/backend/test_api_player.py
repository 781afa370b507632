"""An API that plays replays itself (no queue) and dies: its replays are played again when an
API starts on its host (backend/api_player.py)."""

from __future__ import annotations

import os
import signal
import socket

import httpx
from sqlalchemy import create_engine, text

from backend import api_player
from harness.processes import free_port, start_api, stop, wait_for, wait_healthy
from tests.backend.factories import dead_api_player, evolve_into, make_client, tiny_config

SEEDS = 20


def test_an_api_process_is_known_dead_only_when_its_pid_is_free_or_taken_by_this_one():
    """A live pid is never judged dead (another API, or an unrelated process that reused it),
    nor a name from another host: a live player must never lose its replay."""
    me = api_player.name()
    host = socket.gethostname()
    assert not api_player.known_dead(me)
    assert api_player.known_dead(me.rsplit(":", 1)[0] + ":0ther")  # our pid, another process
    assert api_player.known_dead(dead_api_player())
    assert not api_player.known_dead(f"{api_player.PREFIX}{host}:{os.getppid()}:0ther")
    assert not api_player.known_dead(f"{api_player.PREFIX}elsewhere:{os.getpid()}:0ther")
    for malformed in (f"{api_player.PREFIX}{host}", f"{api_player.PREFIX}{host}:x:y",
                      f"{host}:{os.getpid()}:0ther", "w-1-4242-9f3a1c"):
        assert not api_player.known_dead(malformed), malformed


def test_a_replay_whose_api_is_killed_is_played_again_when_an_api_starts_and_matches_one_unharmed(
        tmp_path):
    """A server without a queue plays a replay in its own thread pool; killed mid-replay, the
    replay stayed running for ever. The next API on the host plays it again."""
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
