"""The hypernetwork encoding's layout, in plain Python (no torch): which chunks make which
policy tensor, where H, the direct biases and the z vectors sit in the genome vector, and so
the genome's size. ``hyper.py`` generates the weights on this layout.

Sizing 'auto' picks H for the policy from a fixed ladder (``AUTO_LADDER``, largest first): the
first rung whose genome is at most ``1 / AUTO_RATIO`` of the policy's parameters, else the
smallest. A stored config with sizing 'auto' is decoded with this ladder, so it never changes:
a new rule would be a new sizing value.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from .architecture import PolicyArchitecture
from .config import PAPER_HYPER_CHUNK, PAPER_HYPER_HIDDEN, PAPER_Z_DIM, HyperConfig

AUTO_RATIO = 4
# (z_dim, H's hidden widths, chunk size), the paper's Table 2 first (Nature-DQN: 6.4x smaller).
AUTO_LADDER: tuple[tuple[int, tuple[int, ...], int], ...] = (
    (PAPER_Z_DIM, PAPER_HYPER_HIDDEN, PAPER_HYPER_CHUNK),
    (32, (64,), 256),
    (16, (32,), 128),
    (8, (16,), 64),
    (8, (16,), 32),
    (4, (8,), 32),
    (4, (8,), 16),
    (2, (4,), 16),
)


@dataclass(frozen=True)
class GeneratedPiece:
    """One policy tensor that H generates: where it goes and which chunks make it."""

    name: str
    policy_start: int
    size: int
    first_chunk: int
    n_chunks: int
    target_std: float


class HyperLayout:
    """Where everything of an HNE genome lives."""

    def __init__(self, architecture: PolicyArchitecture, config: HyperConfig) -> None:
        self.architecture = architecture
        self.config = config
        if config.sizing == "auto":
            for z_dim, hidden, chunk in AUTO_LADDER:
                self._lay_out(z_dim, hidden, chunk)
                if self.genome_size * AUTO_RATIO <= architecture.num_params:
                    break
        else:
            self._lay_out(config.z_dim or PAPER_Z_DIM, config.hidden_sizes or PAPER_HYPER_HIDDEN,
                          config.chunk_size or PAPER_HYPER_CHUNK)

    def _lay_out(self, z_dim: int, hidden_sizes: tuple[int, ...], chunk: int) -> None:
        self.z_dim, self.hidden_sizes, self.chunk_size = z_dim, tuple(hidden_sizes), chunk
        architecture, config = self.architecture, self.config
        pieces, direct, chunks = [], [], 0
        for layer, (w0, b0, end) in zip(architecture.layers, architecture.offsets(), strict=True):
            tensors = [(f"{layer.name}.weight", w0, b0 - w0)]
            if config.generate_biases:
                tensors.append((f"{layer.name}.bias", b0, end - b0))
            else:
                direct.append((b0, end - b0))
            for name, start, size in tensors:
                n = math.ceil(size / chunk)
                pieces.append(GeneratedPiece(name, start, size, chunks, n, layer.init_std))
                chunks += n
        self.pieces = tuple(pieces)
        self.n_chunks = chunks
        # H's layers as (weight offset, bias offset, fan in, fan out) in the genome vector.
        widths = [z_dim, *hidden_sizes, chunk]
        self.h_layers, offset = [], 0
        for n_in, n_out in itertools.pairwise(widths):
            self.h_layers.append((offset, offset + n_in * n_out, n_in, n_out))
            offset += n_in * n_out + n_out
        self.h_size = offset
        self.direct_biases = tuple(direct)  # (policy start, size), stored after H
        self.direct_size = sum(size for _, size in direct)
        self.z_start = self.h_size + self.direct_size
        self.genome_size = self.z_start + self.n_chunks * z_dim

    def describe(self) -> str:
        """H's shape in words, e.g. 'z 4 → 8 → 32 (tanh)'."""
        widths = " → ".join(str(w) for w in (self.z_dim, *self.hidden_sizes, self.chunk_size))
        return f"z {widths} ({self.config.form})"
