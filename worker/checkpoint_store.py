"""The engine's ``Checkpoints`` over the database, for queued ES runs.

A worker keeps the vectors it has read or written in one bounded cache shared by all its runs:
every chunk job of a generation perturbs the same mean, so a worker fetches a 6.8 MB
Nature-DQN mean once per generation, not once per chunk. A vector's name is the digest of its
bytes, so a cached copy can never be out of date; bytes read back are checked against it.
"""

from __future__ import annotations

import torch
from sqlalchemy.orm import Session, sessionmaker

from backend import crud
from worker.evolution.checkpoints import checked, digest_of, to_bytes
from worker.evolution.decoding import ParameterCache
from worker.evolution.exceptions import MissingCheckpointError

CACHE_BYTES = 128 * 1024 * 1024  # a few means and Adam moments of the largest policies


class StoredCheckpoints:
    """Reads any run's vectors by digest; writes go to ``run_id``'s (None: read only)."""

    def __init__(self, sessions: sessionmaker[Session], cache: ParameterCache,
                 run_id: int | None = None) -> None:
        self.sessions = sessions
        self.cache = cache
        self.run_id = run_id

    def for_run(self, run_id: int) -> StoredCheckpoints:
        return StoredCheckpoints(self.sessions, self.cache, run_id)

    def get(self, digest: str) -> torch.Tensor:
        vector = self.cache.get(digest)
        if vector is None:
            with self.sessions() as session:
                data = crud.checkpoint_bytes(session, digest)
            if data is None:
                raise MissingCheckpointError(f"checkpoint {digest} is not in the database")
            vector = checked(digest, data)
            self.cache.put(digest, vector)
        return vector

    def put(self, vector: torch.Tensor) -> str:
        if self.run_id is None:
            raise MissingCheckpointError("checkpoints: this store reads only (no run given)")
        data = to_bytes(vector)
        digest = digest_of(data)
        with self.sessions() as session:
            crud.put_checkpoint(session, self.run_id, digest, data)
        self.cache.put(digest, vector)
        return digest
