"""Encodings: how a genome's parameter vector becomes the policy's weights.

The direct encoding (DNE) is the identity: the genome's vector *is* the policy's flat weight
vector and every mutation targets all of it (target ``theta``). The hypernetwork encoding
(``hyper.py``, HNE) has the same interface: its genome vector holds H and z, and
``policy_params`` generates the weights.
"""

from __future__ import annotations

from typing import Protocol

import torch

from .architecture import PolicyArchitecture, build_architecture
from .config import RunConfig
from .policies import init_std_vector

TARGET_ALL = "theta"


class Encoding(Protocol):
    name: str
    architecture: PolicyArchitecture

    @property
    def genome_size(self) -> int: ...

    @property
    def targets(self) -> dict[str, slice]:
        """The mutable parts of the genome vector, by the names stored in mutations."""
        ...

    @property
    def scale_names(self) -> list[str]:
        """Names of the derived per-layer factors (none for the direct encoding)."""
        ...

    def init_vector(self, generator: torch.Generator) -> torch.Tensor:
        """A fresh genome vector drawn from ``generator`` (seeded with the init seed)."""
        ...

    def init_scales(self, init_vector: torch.Tensor) -> torch.Tensor:
        """The lineage's derived factors, from its initial genome vector."""
        ...

    def parts(self, vector: torch.Tensor) -> dict[str, torch.Tensor]:
        """Named parts of a genome vector worth their own weight statistics."""
        ...

    def policy_params(self, genome_vectors: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
        """(k, genome_size) genome vectors and their lineages' scales → (k, num_params)."""
        ...

    # The layers the forward computes through their factors (HNE, ``factored.py``), by index,
    # and where each layer's tensors sit in what ``forward_params`` returns.
    factored: dict
    forward_offsets: list[tuple[int, int, int]]

    def forward_params(self, genome_vectors: torch.Tensor, scales: torch.Tensor
                       ) -> torch.Tensor:
        """What the policy's forward reads: ``policy_params`` where nothing is factored."""
        ...


class DirectEncoding:
    """DNE: the policy's weights are evolved as they are."""

    name = "direct"

    def __init__(self, architecture: PolicyArchitecture) -> None:
        self.architecture = architecture
        self._std = init_std_vector(architecture)
        self.factored: dict = {}
        self.forward_offsets = architecture.offsets()

    @property
    def genome_size(self) -> int:
        return self.architecture.num_params

    @property
    def targets(self) -> dict[str, slice]:
        return {TARGET_ALL: slice(0, self.genome_size)}

    @property
    def scale_names(self) -> list[str]:
        return []

    def init_vector(self, generator: torch.Generator) -> torch.Tensor:
        vector = torch.randn(self.genome_size, generator=generator, dtype=torch.float32)
        return vector.mul_(self._std)

    def init_scales(self, init_vector: torch.Tensor) -> torch.Tensor:
        return torch.zeros(0)

    def parts(self, vector: torch.Tensor) -> dict[str, torch.Tensor]:
        return {}

    def policy_params(self, genome_vectors: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
        return genome_vectors

    forward_params = policy_params


def build_encoding(config: RunConfig) -> Encoding:
    architecture = build_architecture(config)
    if config.encoding == "hyper":
        from .hyper import HyperEncoding

        return HyperEncoding(architecture, config.hyper)
    return DirectEncoding(architecture)
