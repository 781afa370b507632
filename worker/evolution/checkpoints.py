"""Dense vectors named by their content: an evolution strategy's mean and optimiser moments.

A seed list rebuilds a GA genome from nothing, but an ES mean depends on every fitness the run
has seen, so it is kept as bytes: float32, little-endian, named ``sha256:<hex>`` of exactly
those bytes. A name can therefore never point at two different vectors, any copy can be checked
against it, and a worker that has a vector once never needs to fetch it again.

The engine reads and writes them through ``Checkpoints``; where they live is the caller's
choice (memory here, a run directory for ``hne evolve``, the database for queued runs).
"""

from __future__ import annotations

import hashlib
from typing import Protocol

import numpy as np
import torch

from .exceptions import MissingCheckpointError

DTYPE = np.dtype("<f4")


def to_bytes(vector: torch.Tensor) -> bytes:
    return vector.detach().to(torch.float32).contiguous().numpy().astype(DTYPE).tobytes()


def from_bytes(data: bytes) -> torch.Tensor:
    return torch.from_numpy(np.frombuffer(data, dtype=DTYPE).astype(np.float32))


def digest_of(data: bytes) -> str:
    return "sha256:" + hashlib.sha256(data).hexdigest()


def checked(digest: str, data: bytes) -> torch.Tensor:
    """The vector of ``data``, refusing bytes that are not the named ones."""
    if digest_of(data) != digest:
        raise MissingCheckpointError(f"checkpoint {digest}: the stored bytes do not match it")
    return from_bytes(data)


class Checkpoints(Protocol):
    def get(self, digest: str) -> torch.Tensor:
        """The vector (read-only), or MissingCheckpointError."""
        ...

    def put(self, vector: torch.Tensor) -> str:
        """Keep the vector; its digest. Putting the same vector twice is harmless."""
        ...


class MemoryCheckpoints:
    """In one process: ``loop.run``, tests, and an elite document's embedded vectors."""

    def __init__(self, blobs: dict[str, bytes] | None = None) -> None:
        self.blobs: dict[str, bytes] = dict(blobs or {})
        self._vectors: dict[str, torch.Tensor] = {}

    def get(self, digest: str) -> torch.Tensor:
        vector = self._vectors.get(digest)
        if vector is None:
            data = self.blobs.get(digest)
            if data is None:
                raise MissingCheckpointError(f"checkpoint {digest} is not here")
            vector = self._vectors[digest] = checked(digest, data)
        return vector

    def put(self, vector: torch.Tensor) -> str:
        data = to_bytes(vector)
        digest = digest_of(data)
        self.blobs.setdefault(digest, data)
        return digest
