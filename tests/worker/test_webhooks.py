"""HNE_WEBHOOK_URL: one JSON POST as each run ends, from the process that ended it (a real
worker for a completed run, the API for a cancelled one), to a real HTTP listener; and the
run's log those workers write."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from fastapi.testclient import TestClient

from backend import webhooks
from backend.main import create_app
from backend.settings import Settings
from harness.processes import free_port, redis_server, start_worker, stop, wait_for

CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 2,
          "elite_candidates": 2, "validation_episodes": 2, "max_generations": 2,
          "test_episodes": 2, "seed": 3}


@pytest.fixture
def listener():
    """A real HTTP server on a free port that keeps every JSON body POSTed to it."""
    received: list[dict] = []

    class Hook(BaseHTTPRequestHandler):
        def do_POST(self):
            length = int(self.headers.get("Content-Length", 0))
            received.append(json.loads(self.rfile.read(length)))
            self.send_response(204)
            self.end_headers()

        def log_message(self, *args):  # quiet
            pass

    server = ThreadingHTTPServer(("127.0.0.1", free_port()), Hook)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}/hook", received
    server.shutdown()


def test_a_run_that_completes_or_is_cancelled_is_announced_once(tmp_path, listener):
    url, received = listener
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        settings = Settings(database_url=database_url, redis_url=redis_url, webhook_url=url)
        with TestClient(create_app(settings)) as client:
            worker = start_worker(redis_url, database_url, "w1", log=tmp_path / "w1.log",
                                  HNE_WEBHOOK_URL=url)
            try:
                done = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
                wait_for(lambda: any(r["run"]["id"] == done for r in received), timeout=120)
                stopped = client.post("/api/v1/runs", json={"config": {
                    **CONFIG, "max_generations": 500}}).json()["id"]
                client.post(f"/api/v1/runs/{stopped}/cancel")
                wait_for(lambda: any(r["run"]["id"] == stopped for r in received), timeout=30)
                stored = client.get(f"/api/v1/runs/{done}").json()
                # The run's log says what the worker did, a line each (worker/run_log.py).
                lines = client.get(f"/api/v1/runs/{done}/log").json()
            finally:
                stop(worker)
    by_run = {r["run"]["id"]: r for r in received}
    assert len(received) == 2 and set(by_run) == {done, stopped}
    assert by_run[done]["status"] == "completed" and by_run[done]["event"] == "run.ended"
    assert by_run[done]["run"]["test_score"] == stored["test_score"] is not None
    assert by_run[done]["path"] == f"/api/v1/runs/{done}"
    assert by_run[stopped]["status"] == "cancelled"
    texts = [line["text"] for line in lines]
    assert texts[0] == "started"
    assert {line["worker"].split("-")[0] for line in lines} == {"w1"}  # its incarnation's name
    assert any(t.startswith("generation 0 evaluate: chunk 1 of") for t in texts)
    assert any(t.startswith("generation 1 stored: elite validation mean") for t in texts)
    assert texts[-1].startswith("final test stored: mean")


def test_a_hook_that_is_down_costs_a_warning_not_the_run(caplog):
    class Run:
        id, name, status, env_id, algorithm, encoding, seed = 7, "r", "failed", "e", "ga", \
            "direct", 0
        group_name, tags, generations_done, frames_total = None, [], 1, 10
        best_score = last_score = test_score = None
        error = "x" * 5000

    down = Settings(webhook_url=f"http://127.0.0.1:{free_port()}/hook")
    assert webhooks.announce_end(down, Run()) is False
    assert "did not take the end of run 7" in caplog.text
    assert webhooks.announce_end(Settings(), Run()) is False  # none configured: nothing sent
    assert len(webhooks.payload(Run())["run"]["error"]) == 2000
