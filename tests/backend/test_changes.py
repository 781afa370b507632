"""The change sequence (backend/changes.py): which writes move it, and that it follows commit
order even under concurrent writers, on SQLite and Postgres."""

from __future__ import annotations

import random
import threading

from sqlalchemy import select

from backend import changes, crud
from backend.db import make_engine, session_factory
from backend.models import ChunkResult, Replay, Run
from backend.status import RunStatus
from tests.backend.factories import make_client, tiny_config


def _seq_of(sessions, run_id: int) -> int:
    with sessions() as session:
        return session.scalar(select(Run.change_seq).where(Run.id == run_id))


def test_every_write_a_stream_cares_about_moves_the_runs_change_seq(database_url):
    published = []
    with make_client(database_url) as client:
        sessions = session_factory(client.app.state.engine, published.append)
        created = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        other = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        seqs = [_seq_of(sessions, created)]
        client.patch(f"/api/v1/runs/{created}", json={"notes": "edited"})
        seqs.append(_seq_of(sessions, created))
        with sessions() as session:  # started: the run's first phase
            crud.init_state(session, created, {"generation": 0, "phase": "evaluate"})
        seqs.append(_seq_of(sessions, created))
        with sessions() as session:  # a chunk stored: progress within a phase
            crud.store_chunk(session, created, 0, "evaluate", 0, returns=[[1.0]],
                             lengths=[[1]], frames=4, steps=1, wall_s=0.1, decode_s=0.0,
                             worker="w")
        seqs.append(_seq_of(sessions, created))
        with sessions() as session:  # a replay of the run finishing
            session.add(Replay(run_id=created, status="queued", document={}, seeds=[1]))
            session.commit()
        seqs.append(_seq_of(sessions, created))
        with sessions() as session:
            crud.set_status(session, created, RunStatus.CANCELLED)
        seqs.append(_seq_of(sessions, created))
        untouched = _seq_of(sessions, other)
        client.delete(f"/api/v1/runs/{other}")
        with sessions() as session:
            found = changes.changes_since(session, seqs[-1])
            nothing = changes.changes_since(session, found.seq)
            last = changes.current_seq(session)
    assert seqs == sorted(set(seqs)), "each write moved the run's number forward"
    assert untouched < seqs[-1] and published == seqs[2:]  # this factory's own commits
    assert [run.id for run in found.runs] == [] and [r for _, r in found.deleted] == [other]
    assert found.seq == last and nothing.runs == [] and nothing.deleted == []


def test_a_rolled_back_write_moves_nothing(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        sessions = client.app.state.sessions
        with sessions() as session:  # in its first phase: its chunks are wanted
            crud.init_state(session, run_id, {"generation": 0, "phase": "evaluate"})
        before = _seq_of(sessions, run_id)
        with sessions() as session:
            crud.get_run(session, run_id).notes = "never stored"
            session.flush()
            session.rollback()
            assert changes.current_seq(session) == before
        with sessions() as session:  # a duplicate chunk: refused by its unique key
            for _ in range(2):
                stored = crud.store_chunk(session, run_id, 0, "evaluate", 0, returns=[[1.0]],
                                          lengths=[[1]], frames=4, steps=1, wall_s=0.1,
                                          decode_s=0.0, worker="w")
            assert stored == crud.ChunkStored.DUPLICATE
            assert changes.current_seq(session) == before + 1


def test_a_finished_replay_does_not_count_as_progress_of_its_run(database_url):
    """backend/stalls.py judges a run by updated_at: a change number alone must not touch it."""
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
        sessions = client.app.state.sessions
        with sessions() as session:
            stamped = crud.get_run(session, run_id).updated_at
            session.add(Replay(run_id=run_id, status="completed", document={}, seeds=[1]))
            session.commit()
        with sessions() as session:
            run = crud.get_run(session, run_id)
            assert run.updated_at == stamped and run.change_seq > 1


def test_a_reader_that_saw_number_s_has_seen_every_change_up_to_s(database_url):
    """Concurrent writers commit in a random order; a reader alternating between the counter
    and the rows must never find a change numbered at most what it read missing (with a
    plain database sequence, numbers are taken in one order and committed in another)."""
    with make_client(database_url) as client:
        ids = [client.post("/api/v1/runs", json={"config": tiny_config(seed=s)}).json()["id"]
               for s in range(4)]
        engine = make_engine(database_url)
        taken = threading.local()  # publish runs in the committing thread, after its commit
        sessions = session_factory(engine, lambda seq: setattr(taken, "seq", seq))
        numbered: dict[int, int] = {}  # chunk -> the number its commit took
        done = threading.Event()

        def write(worker: int) -> None:
            rng = random.Random(worker)
            for k in range(20):
                chunk = worker * 100 + k
                with sessions() as session:
                    session.add(ChunkResult(run_id=rng.choice(ids), generation=0,
                                            phase="evaluate", chunk=chunk, returns=[[0.0]],
                                            lengths=[[1]], frames=1, steps=1, wall_s=0.0,
                                            decode_s=0.0, worker=str(worker)))
                    session.commit()
                numbered[chunk] = taken.seq

        observations = []

        def read() -> None:
            with sessions() as session:
                while not done.is_set():
                    seen = changes.current_seq(session)
                    session.commit()  # a new snapshot for the rows, as the feed's next read
                    visible = set(session.scalars(select(ChunkResult.chunk)))
                    session.commit()
                    observations.append((seen, visible))

        reader = threading.Thread(target=read)
        reader.start()
        writers = [threading.Thread(target=write, args=(w,)) for w in range(4)]
        for thread in writers:
            thread.start()
        for thread in writers:
            thread.join()
        done.set()
        reader.join()
        engine.dispose()
    assert sorted(numbered.values()) == list(range(min(numbered.values()),
                                                   max(numbered.values()) + 1))
    for seen, visible in observations:
        missing = {chunk for chunk, seq in numbered.items() if seq <= seen} - visible
        assert not missing, f"read {seen} but chunks {sorted(missing)} were not visible"
