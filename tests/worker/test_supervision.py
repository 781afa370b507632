"""Worker incarnations and the supervisor's restarts, through real processes and a real Redis.

A worker restarted under the name of one that was SIGKILLed is a new incarnation (no clash
with the dead one's registration, which RQ keeps for the job's whole timeout), the dead one is
registered dead by a reconciler, a worker whose RQ loop ends on an error lives on, and a child
that keeps dying is restarted with a back-off."""

from __future__ import annotations

import itertools
import signal
import time

from fastapi.testclient import TestClient
from redis import Redis
from rq import Queue, Worker

from backend.main import create_app
from backend.queue import QUEUE_NAME
from backend.settings import Settings
from harness.processes import redis_server, start_worker, stop, wait_alive, wait_for
from tests.backend.factories import tiny_config
from worker.up import BACKOFF_FIRST_S, Supervisor


def _listed(redis_url: str) -> list[str]:
    return sorted(w.name for w in Worker.all(connection=Redis.from_url(redis_url)))


def test_a_worker_restarted_under_a_killed_ones_name_runs_and_the_dead_one_is_buried(
        tmp_path):
    from backend.migrate import upgrade

    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    upgrade(database_url)
    with redis_server(tmp_path) as redis_url:
        first = start_worker(redis_url, database_url, "slot-1", log=tmp_path / "first.log")
        wait_alive(redis_url, first, "slot-1")
        (dead,) = wait_for(lambda: _listed(redis_url), timeout=60)
        assert dead.startswith("slot-1-") and dead != "slot-1"
        first.send_signal(signal.SIGKILL)
        first.wait()
        second = start_worker(redis_url, database_url, "slot-1", log=tmp_path / "second.log")
        try:
            wait_alive(redis_url, second, "slot-1")
            # The new incarnation registers beside its ghost; a reconciler then buries it.
            wait_for(lambda: len(_listed(redis_url)) == 2, timeout=60)
            (alive,) = wait_for(lambda: (names := _listed(redis_url)) == [
                n for n in names if n != dead] and names, timeout=60)
            assert alive.startswith("slot-1-") and alive != dead
            assert second.poll() is None
        finally:
            stop(second)


def test_a_worker_whose_rq_loop_ends_on_an_error_lives_on_and_plays_the_next_run(tmp_path):
    """RQ's loop quits on any error it does not handle and returns as if asked to stop. The
    trigger here is deterministic: RQ's intermediate list, which its registry clean-up reads
    at start, holds a string. (The same return follows a Redis timeout, or Redis coming back
    between a failed job finish and RQ's teardown.) The process must live on, not exit."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        connection = Redis.from_url(redis_url)
        intermediate = Queue(QUEUE_NAME, connection=connection).intermediate_queue_key
        connection.set(intermediate, "not a list")
        app = create_app(Settings(database_url=database_url, redis_url=redis_url))
        with TestClient(app) as client:
            worker = start_worker(redis_url, database_url, "slot-1", log=tmp_path / "w.log")
            try:
                wait_for(lambda: "starting again as a new incarnation" in worker.output(),
                         timeout=60)
                assert "found an unhandled exception, quitting" in worker.output()
                connection.delete(intermediate)
                run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
                wait_for(lambda: client.get(f"/api/v1/runs/{run_id}").json()["status"]
                         == "completed", timeout=120)
                assert worker.poll() is None, worker.output()
            finally:
                stop(worker)


def test_a_child_that_keeps_dying_is_restarted_with_a_doubling_back_off(tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.setenv("HNE_DATA_DIR", str(tmp_path))
    supervisor = Supervisor(port=0, workers=0, host="127.0.0.1")
    supervisor.data = tmp_path
    (tmp_path / "logs").mkdir()
    supervisor._spawn("crasher", ["false"])
    starts, deadline = [], time.monotonic() + 20
    last = supervisor.children["crasher"].process
    while len(starts) < 3 and time.monotonic() < deadline:
        supervisor.restart_exited(time.monotonic())
        if supervisor.children["crasher"].process is not last:
            last = supervisor.children["crasher"].process
            starts.append(time.monotonic())
        time.sleep(0.02)
    supervisor.stop()
    gaps = [b - a for a, b in itertools.pairwise(starts)]
    assert len(starts) == 3 and gaps[0] >= 2 * BACKOFF_FIRST_S * 0.9 and gaps[1] >= gaps[0] * 1.8
    printed = capsys.readouterr().out
    assert printed.count("crasher exited") == 3  # a line a restart, never a stream
    assert "starting it again in 0.5 s" in printed and "in 2 s" in printed
