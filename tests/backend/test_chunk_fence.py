"""crud.store_chunk's fence: a chunk's results are accepted once, and only while its run is in
that phase (SQLite and Postgres). A worker paused or cut off past its heartbeat wakes up with a
chunk that was played again elsewhere; after the run moved on, its late result must be refused,
not stored into a phase that is over (tests/worker/test_hosts.py does it through real hosts)."""

from __future__ import annotations

import random
import threading

from sqlalchemy import func, select

from backend import changes, crud
from backend.models import ChunkResult, Run
from tests.backend.factories import make_client, tiny_config

STORED, DUPLICATE, STALE = (crud.ChunkStored.STORED, crud.ChunkStored.DUPLICATE,
                            crud.ChunkStored.STALE)


def _offer(session, run_id: int, generation: int, phase: str, chunk: int,
           worker: str = "w") -> crud.ChunkStored:
    return crud.store_chunk(session, run_id, generation, phase, chunk, returns=[[1.0]],
                            lengths=[[1]], frames=4, steps=1, wall_s=0.1, decode_s=0.0,
                            worker=worker)


def _started(client, seed: int = 1) -> int:
    """A run at generation 0's evaluate phase (the state's other fields do not matter here)."""
    run_id = client.post("/api/v1/runs", json={"config": tiny_config(seed=seed)}).json()["id"]
    with client.app.state.sessions() as session:
        crud.init_state(session, run_id, {"generation": 0, "phase": "evaluate"})
    return run_id


def _advance(session, run_id: int, generation: int, phase: str, to: tuple[int, str]) -> bool:
    return crud.advance_run(session, run_id, generation, phase,
                            {"generation": to[0], "phase": to[1]}, None)


def _rows(session, run_id: int, generation: int, phase: str) -> int:
    return session.scalar(select(func.count()).select_from(ChunkResult).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase))


def test_a_chunk_is_stored_once_in_its_phase_and_refused_once_the_run_moved_on(database_url):
    with make_client(database_url) as client:
        run_id = _started(client)
        with client.app.state.sessions() as session:
            assert _offer(session, run_id, 0, "evaluate", 0) == STORED
            assert _offer(session, run_id, 0, "evaluate", 0, worker="late") == DUPLICATE
            assert _offer(session, run_id, 1, "evaluate", 0) == STALE  # not there yet
            assert _advance(session, run_id, 0, "evaluate", (0, "validate"))
            seq = changes.current_seq(session)
            # The woken worker's chunk, played again elsewhere and dropped with its phase:
            assert _offer(session, run_id, 0, "evaluate", 0, worker="woken") == STALE
            assert _offer(session, run_id, 0, "evaluate", 3, worker="woken") == STALE
            assert _rows(session, run_id, 0, "evaluate") == 0
            assert changes.current_seq(session) == seq, "a refused chunk writes nothing"
            assert _offer(session, run_id, 0, "validate", 0) == STORED
            assert session.get(Run, run_id).state == {"generation": 0, "phase": "validate"}


def test_chunks_racing_the_advance_past_their_phase_never_outlive_that_phase(database_url):
    """Two late chunks and the advance race from three connections, at seeded offsets: in any
    order, each chunk is either refused or dropped with its phase, and no two of them wait on
    each other for ever (two FOR SHARE locks, each then asked to become the change number's
    FOR NO KEY UPDATE, deadlock on Postgres)."""
    rng = random.Random(35)
    with make_client(database_url) as client:
        sessions = client.app.state.sessions
        run_id = _started(client)
        outcomes = []
        for generation in range(24):
            with sessions() as session:
                _offer(session, run_id, generation, "evaluate", 0)
            gate = threading.Barrier(3)
            got: dict[str, object] = {}

            def act(name: str, work, offset: float, got=got, gate=gate) -> None:
                gate.wait()
                threading.Event().wait(offset)
                try:
                    with sessions() as session:
                        got[name] = work(session)
                except Exception as error:  # the assertion below names it
                    got[name] = error

            works = {
                "advance": lambda s, g=generation: _advance(s, run_id, g, "evaluate",
                                                            (g + 1, "evaluate")),
                "chunk 1": lambda s, g=generation: _offer(s, run_id, g, "evaluate", 1, "woken"),
                "chunk 2": lambda s, g=generation: _offer(s, run_id, g, "evaluate", 2, "late"),
            }
            threads = [threading.Thread(target=act, args=(name, work, rng.uniform(0.0, 0.01)))
                       for name, work in works.items()]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join(timeout=60)
                assert not thread.is_alive(), "a store or an advance hung on the other"
            assert got["advance"] is True, got
            assert {got["chunk 1"], got["chunk 2"]} <= {STORED, STALE}, got
            outcomes += [got["chunk 1"], got["chunk 2"]]
            with sessions() as session:
                assert _rows(session, run_id, generation, "evaluate") == 0, (
                    f"generation {generation}: a chunk outlived its phase ({got})")
    assert STALE in outcomes, "the offsets never put a chunk after the advance"
