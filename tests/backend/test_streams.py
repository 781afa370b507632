"""Live streams through the change feed: across processes, after reconnects, with lost
notifications, a flushed or restarted Redis, and under the per-process stream cap."""

from __future__ import annotations

import contextlib
import json
import threading
import time
from dataclasses import dataclass, field

import httpx
import psycopg
import pytest
from sqlalchemy import make_url

from backend import changes, crud
from backend.db import make_engine, session_factory
from harness.processes import (
    RedisProcess,
    free_port,
    start_api,
    start_worker,
    stop,
    wait_for,
    wait_healthy,
)
from tests.backend.factories import evolve_into, make_client, tiny_config


def parse(lines) -> list[tuple[str | None, str, dict]]:
    """(id, event, data) of each complete event in these lines of a stream."""
    events, event_id, kind = [], None, None
    for line in lines:
        if line.startswith("id: "):
            event_id = line[4:]
        elif line.startswith("event: "):
            kind = line[7:]
        elif line.startswith("data: "):
            events.append((event_id, kind, json.loads(line[6:])))
            event_id = None
    return events


@dataclass
class Listener:
    """An SSE client in a thread: every event it got, with when it got it."""

    url: str
    headers: dict[str, str] = field(default_factory=dict)
    events: list[tuple[float, str | None, str, dict]] = field(default_factory=list)
    status: int | None = None
    closed: threading.Event = field(default_factory=threading.Event)

    def start(self) -> Listener:
        threading.Thread(target=self._read, daemon=True).start()
        wait_for(lambda: self.status is not None, timeout=30)
        return self

    def _read(self) -> None:
        with contextlib.suppress(httpx.HTTPError):  # the server stopped at the end of the test
            self._follow()

    def _follow(self) -> None:
        with httpx.Client(timeout=httpx.Timeout(60, read=None)) as client, \
                client.stream("GET", self.url, headers=self.headers) as response:
            self.status = response.status_code
            event_id, kind = None, None
            for line in response.iter_lines():
                if self.closed.is_set():
                    return
                if line.startswith("id: "):
                    event_id = line[4:]
                elif line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: "):
                    self.events.append((time.monotonic(), event_id, kind,
                                        json.loads(line[6:])))
                    event_id = None

    def of(self, kind: str) -> list[dict]:
        return [data for _, _, k, data in self.events if k == kind]


@pytest.mark.processes
def test_a_generation_stored_by_a_worker_process_reaches_streams_of_other_api_processes(
        tmp_path):
    """A worker process stores; two API processes (one of them `hne serve --workers 2`)
    each stream it, with every generation in order."""
    redis = RedisProcess(tmp_path)
    redis_url = redis.start()
    database = f"sqlite:///{tmp_path / 'hne.db'}"
    ports = [free_port(), free_port()]
    apis = [start_api(database, ports[0], redis_url, log=tmp_path / "api-1.log"),
            start_api(database, ports[1], redis_url, workers=2, log=tmp_path / "api-2.log")]
    worker = None
    try:
        for port in ports:
            wait_healthy(f"http://127.0.0.1:{port}/api/v1")
        run = httpx.post(f"http://127.0.0.1:{ports[0]}/api/v1/runs", json={
            "config": tiny_config(max_generations=4)}).json()
        listeners = [Listener(f"http://127.0.0.1:{port}/api/v1/{path}").start()
                     for port in ports[1:] for path in (f"runs/{run['id']}/events",
                                                        "runs-events", "runs-events")]
        worker = start_worker(redis_url, database, "streams", log=tmp_path / "worker.log")
        wait_for(lambda: listeners[0].of("end"), timeout=240)
        wait_for(lambda: all(any(r["status"] == "completed" for r in lst.of("run"))
                             for lst in listeners[1:]), timeout=30)
    finally:
        for process in [*apis, *([worker] if worker else [])]:
            stop(process)
        redis.stop()
    assert [g["index"] for g in listeners[0].of("generation")] == [0, 1, 2, 3]
    assert listeners[0].of("status")[-1]["status"] == "completed"
    for stream in listeners[1:]:  # every list stream, on either process, saw it advance
        done = [r["generations_done"] for r in stream.of("run") if r["id"] == run["id"]]
        assert done == sorted(done) and done[-1] == 4


def test_reconnecting_with_last_event_id_replays_exactly_the_missed_events(database_url):
    with make_client(database_url) as client:
        ids = [client.post("/api/v1/runs", json={"config": tiny_config(seed=s)}).json()["id"]
               for s in range(3)]
        with client.app.state.sessions() as session:
            now = changes.current_seq(session)
        # the feed reads changes a moment after they commit: let it catch up, so that the
        # 'ready' event's id is the sequence after the three runs were made
        wait_for(lambda: client.get("/api/v1/health").json()["streams"]["seq"] == now, 10)
        with client.stream("GET", "/api/v1/runs-events") as stream:
            ready = parse(line for line, _ in zip(stream.iter_lines(), range(3), strict=False))[0]
        seen = int(ready[0])
        client.patch(f"/api/v1/runs/{ids[0]}", json={"notes": "while away"})
        created = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        client.delete(f"/api/v1/runs/{ids[1]}")
        evolve_into(client.app.state.sessions, ids[2])

        def missed(headers: dict, app_client) -> list:
            with app_client.stream("GET", "/api/v1/runs-events", headers=headers) as stream:
                lines = []
                for line in stream.iter_lines():
                    lines.append(line)
                    got = parse(lines)
                    if got and got[-1][2].get("id") == ids[2] and got[-1][1] == "run" and \
                            got[-1][2]["status"] == "completed":
                        return got
            raise AssertionError("the stream ended")

        from_memory = missed({"Last-Event-ID": str(seen)}, client)
        with client.stream("GET", f"/api/v1/runs/{ids[2]}/events",
                           headers={"Last-Event-ID": "1"}) as stream:
            run_events = parse(stream.iter_lines())
        with client.stream("GET", f"/api/v1/runs/{ids[2]}/events",
                           headers={"Last-Event-ID": "0"}) as stream:  # 0 is an id too
            after_first = [d["index"] for _, k, d in parse(stream.iter_lines())
                           if k == "generation"]
    with make_client(database_url) as fresh:  # a new process: nothing in memory
        from_database = missed({"Last-Event-ID": str(seen)}, fresh)
    for got in (from_memory, from_database):
        # each run in the order of its first change after `seen` (from memory, a run that
        # moved several times comes once per move the feed read, its state each time)
        assert list(dict.fromkeys((kind, data["id"]) for _, kind, data in got)) == [
            ("run", ids[0]), ("run", created), ("deleted", ids[1]), ("run", ids[2])]
        assert got[0][2]["notes"] == "while away"
        done = [data["generations_done"] for _, _, data in got if data["id"] == ids[2]]
        assert done == sorted(done) and done[-1] == 3
        assert [int(i) for i, _, _ in got] == sorted(int(i) for i, _, _ in got)
        assert all(int(i) > seen for i, _, _ in got)
    assert [(i, data["index"]) for i, kind, data in run_events if kind == "generation"] == [
        ("2", 2)]  # tiny_config has 3 generations; 0 and 1 were seen
    assert run_events[-1][1] == "end" and after_first == [1, 2]


def test_a_change_whose_notification_is_lost_is_caught_up_by_the_sequence(tmp_path):
    """The API listens on Redis; a writer that never publishes (a lost message) is still
    streamed, found by the feed's read of the sequence."""
    redis = RedisProcess(tmp_path)
    database = f"sqlite:///{tmp_path / 'hne.db'}"
    with make_client(database, redis_url=redis.start()) as client:
        wait_for(lambda: client.get("/api/v1/health").json()["streams"]["listening"]
                 == ["redis"], timeout=20)
        run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        silent = session_factory(make_engine(database))  # publishes nothing
        writer = threading.Thread(target=evolve_into, args=(silent, run_id, 0.3))
        with client.stream("GET", f"/api/v1/runs/{run_id}/events") as stream:
            writer.start()
            events = []
            for line in stream.iter_lines():
                events.append(line)
                if line == "event: end":
                    break
        writer.join()
    redis.stop()
    assert [data["index"] for _, kind, data in parse(events) if kind == "generation"] == [
        0, 1, 2]


def test_streams_keep_working_when_redis_is_flushed_or_restarted(tmp_path):
    redis = RedisProcess(tmp_path)
    database = f"sqlite:///{tmp_path / 'hne.db'}"
    redis_url = redis.start()
    with make_client(database, redis_url=redis_url) as client:
        health = lambda: client.get("/api/v1/health").json()["streams"]  # noqa: E731
        wait_for(lambda: health()["listening"] == ["redis"], timeout=20)
        worker_sessions = session_factory(make_engine(database),
                                          changes.redis_publisher(redis_url))
        run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        with client.stream("GET", "/api/v1/runs-events") as stream:
            lines = stream.iter_lines()
            assert parse([next(lines) for _ in range(3)])[0][1] == "ready"
            from redis import Redis

            Redis.from_url(redis_url).flushall()
            with worker_sessions() as session:
                crud.update_run(session, run_id, _notes("after a flush"))
            assert _next_run(lines)["notes"] == "after a flush"
            redis.kill()  # no pub/sub at all: the feed reads the sequence
            with worker_sessions() as session:
                crud.update_run(session, run_id, _notes("without Redis"))
            assert _next_run(lines)["notes"] == "without Redis"
            redis.start()  # the listener comes back by itself
            wait_for(lambda: health()["listening"] == ["redis"], timeout=20)
            with worker_sessions() as session:
                crud.update_run(session, run_id, _notes("Redis is back"))
            assert _next_run(lines)["notes"] == "Redis is back"
    redis.stop()


def _notes(text: str):
    from backend.schemas import RunUpdate

    return RunUpdate(notes=text)


def _next_run(lines) -> dict:
    buffer = []
    for line in lines:
        buffer.append(line)
        found = [data for _, kind, data in parse(buffer) if kind == "run"]
        if found:
            return found[0]
    raise AssertionError("the stream ended")


@pytest.mark.processes
def test_streams_over_the_cap_get_503_and_a_closed_stream_frees_its_place_at_once(tmp_path):
    port = free_port()
    api = start_api(f"sqlite:///{tmp_path / 'hne.db'}", port, log=tmp_path / "api.log",
                    HNE_MAX_STREAMS="2")
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        wait_healthy(base)
        open_now = lambda: httpx.get(f"{base}/health").json()["streams"]["open"]  # noqa: E731
        first, second = Listener(f"{base}/runs-events").start(), \
            Listener(f"{base}/runs-events").start()
        refused = httpx.get(f"{base}/runs-events")
        first.closed.set()
        httpx.post(f"{base}/runs", json={"config": tiny_config()})  # wakes the reader
        wait_for(lambda: open_now() == 1, timeout=2)  # dropped within the second
        third = Listener(f"{base}/runs-events").start()
    finally:
        stop(api)
    assert (first.status, second.status, third.status) == (200, 200, 200)
    assert refused.status_code == 503 and int(refused.headers["retry-after"]) > 0
    assert refused.json()["detail"][0]["field"] == "request"
    assert "HNE_MAX_STREAMS" in refused.json()["detail"][0]["message"]


def test_postgres_delivers_a_notification_with_each_committed_change(postgres_url):
    """Where Postgres is the database, every commit that moves the sequence notifies its
    listeners with the new value, whoever wrote it, and only once it has committed."""
    with make_client(postgres_url, redis_url=None) as client:
        conninfo = make_url(postgres_url).set(drivername="postgresql").render_as_string(
            hide_password=False)
        with psycopg.connect(conninfo, autocommit=True) as listener:
            listener.execute(f"LISTEN {changes.POSTGRES_CHANNEL}")
            run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
            sessions = session_factory(make_engine(postgres_url))
            with sessions() as session:
                crud.get_run(session, run_id).notes = "rolled back"
                session.flush()
                session.rollback()
                crud.update_run(session, run_id, _notes("committed"))
                seq = changes.current_seq(session)
            got = [int(n.payload) for n in listener.notifies(timeout=2, stop_after=3)]
        wait_for(lambda: client.get("/api/v1/health").json()["streams"]["listening"],
                 timeout=20)
        streams = client.get("/api/v1/health").json()["streams"]
    assert got == [seq - 1, seq]  # the run's creation, then the commit; not the rollback
    assert streams["sources"] == ["postgres"] and streams["listening"] == ["postgres"]
