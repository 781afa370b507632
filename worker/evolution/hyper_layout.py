"""The hypernetwork encoding's layout, in plain Python (no torch): which chunks make which
policy tensor, where H, the direct biases and the z vectors sit in the genome vector, and so
the genome's size. ``hyper.py`` generates the weights on this layout.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from .architecture import PolicyArchitecture
from .config import HyperConfig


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
        chunk = config.chunk_size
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
        widths = [config.z_dim, *config.hidden_sizes, chunk]
        self.h_layers, offset = [], 0
        for n_in, n_out in itertools.pairwise(widths):
            self.h_layers.append((offset, offset + n_in * n_out, n_in, n_out))
            offset += n_in * n_out + n_out
        self.h_size = offset
        self.direct_biases = tuple(direct)  # (policy start, size), stored after H
        self.direct_size = sum(size for _, size in direct)
        self.z_start = self.h_size + self.direct_size
        self.genome_size = self.z_start + self.n_chunks * config.z_dim

