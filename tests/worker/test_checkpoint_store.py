"""A worker reads an ES mean from the database once, however many chunks perturb it."""

from __future__ import annotations

import contextlib

import pytest
import torch
from sqlalchemy import event

from backend.db import make_engine, session_factory
from harness.databases import postgres_database
from tests.backend.factories import make_client, tiny_config
from worker.checkpoint_store import StoredCheckpoints
from worker.evolution.decoding import ParameterCache
from worker.evolution.exceptions import MissingCheckpointError


@pytest.fixture(params=["sqlite", "postgres"])
def sessions(request, tmp_path):
    """The engine and sessions of a migrated database with one run in it, and its id."""
    with contextlib.ExitStack() as stack:
        url = f"sqlite:///{tmp_path / 'hne.db'}" if request.param == "sqlite" else \
            stack.enter_context(postgres_database())
        with make_client(url) as client:
            run_id = client.post("/api/v1/runs", json={"config": tiny_config()}).json()["id"]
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
