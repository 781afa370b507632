"""A worker reads an ES mean from the database once, however many chunks perturb it."""

from __future__ import annotations

import contextlib

import pytest
import torch
from sqlalchemy import event, select

from backend import crud
from backend.db import make_engine, session_factory
from backend.models import Checkpoint, Elite
from harness.databases import postgres_database
from tests.backend.factories import evolve_into, make_client, tiny_config
from worker.checkpoint_store import StoredCheckpoints
from worker.evolution.decoding import ParameterCache
from worker.evolution.exceptions import MissingCheckpointError

ES_RUN = tiny_config(algorithm="es", population_size=6, max_generations=5, sigma=0.05)


@pytest.fixture(params=["sqlite", "postgres"])
def sessions(request, tmp_path):
    """The engine and sessions of a migrated database with one ES run in it, and its id."""
    with contextlib.ExitStack() as stack:
        url = f"sqlite:///{tmp_path / 'hne.db'}" if request.param == "sqlite" else \
            stack.enter_context(postgres_database())
        with make_client(url) as client:
            run_id = client.post("/api/v1/runs", json={"config": ES_RUN}).json()["id"]
        engine = make_engine(url)
        yield engine, session_factory(engine), run_id
        engine.dispose()


def test_a_mean_is_fetched_once_and_then_served_from_the_workers_cache(sessions):
    engine, factory, run_id = sessions
    vector = torch.randn(50_000, generator=torch.Generator().manual_seed(1))
    digest = StoredCheckpoints(factory, ParameterCache(1 << 26), run_id).put(vector)
    reads = []
    event.listen(engine, "before_cursor_execute",
                 lambda *args: reads.append(args[2]) if "checkpoints" in args[2] else None)
    reader = StoredCheckpoints(factory, ParameterCache(1 << 26))  # another worker, cold
    for _ in range(10):  # ten chunks of one generation
        assert torch.equal(reader.get(digest), vector)
    assert len(reads) == 1


def test_a_missing_or_corrupted_checkpoint_is_refused_by_name(sessions):
    _, factory, run_id = sessions
    store = StoredCheckpoints(factory, ParameterCache(1 << 26), run_id)
    with pytest.raises(MissingCheckpointError, match="sha256:" + "0" * 64):
        store.get("sha256:" + "0" * 64)
    digest = store.put(torch.ones(8))
    from sqlalchemy import update

    from backend.models import Checkpoint

    with factory() as session:
        session.execute(update(Checkpoint).values(data=torch.zeros(8).numpy().tobytes()))
        session.commit()
    with pytest.raises(MissingCheckpointError, match="do not match"):
        StoredCheckpoints(factory, ParameterCache(1 << 26)).get(digest)
    with pytest.raises(MissingCheckpointError, match="reads only"):
        StoredCheckpoints(factory, ParameterCache(1 << 26)).put(torch.ones(8))


def test_an_es_run_keeps_one_mean_per_generation_and_no_old_adam_moments(sessions):
    """Issue 32: the stored bytes per generation are bounded by one mean; every generation's
    elite still replays (its base is kept), and the last state can go on (its moments are)."""
    _, factory, run_id = sessions
    reports = evolve_into(factory, run_id, stored_checkpoints=True)
    with factory() as session:
        run = crud.get_run(session, run_id)
        stored = {c.digest: c.size for c in session.scalars(
            select(Checkpoint).where(Checkpoint.run_id == run_id))}
        bases = {e.genome["base"] for e in session.scalars(
            select(Elite).where(Elite.run_id == run_id))}
        state = run.state
        documents = [crud.elite_document(session, run_id, r.generation) for r in reports]
    vector_bytes = 4 * reports[0].genome_size
    assert len(reports) == 5 and bases <= set(stored)
    assert {state["mean"], state["adam_m"], state["adam_v"]} <= set(stored)
    # One mean per generation (and the initial one), the moments of the last two states.
    assert len(stored) <= len(reports) + 1 + 4
    assert sum(stored.values()) <= (len(reports) + 5) * vector_bytes
    for document in documents:
        assert document.genome_object().base in document.checkpoints
