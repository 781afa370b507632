"""HNE: the hypernetwork (indirect) encoding, after Ha, Dai & Le (2016), "static hypernetworks".

The genome vector is ``[H | direct biases | z]``: the parameters of a small MLP H
(``z_dim → hidden... → chunk_size``), the policy's biases when they are not generated, and one
embedding per chunk. Every policy weight tensor is cut into chunks of ``chunk_size`` values;
chunk c of layer l is ``scale_l * H(z_c)``. Mutations target ``H`` (H and the direct biases) or
``z``. The policy's weights are never stored: they are generated from the decoded genome, which
always starts from the *original* z and replays the mutations in order (the paper's bug was to
save the evolved z and mutate it again; a test pins that this cannot happen).

``layer scale``: the paper found generated weights "in the hundreds". In ``auto`` mode each
layer's factor is derived once, from the lineage's initial genome (so from its init seed), to
make the generated layer's std equal the direct encoding's init std for that layer; the factors
are not evolved. ``constant`` mode uses the paper's single multiplication constant instead.
"""

from __future__ import annotations

import math

import torch

from .architecture import PolicyArchitecture
from .config import HyperConfig
from .hyper_layout import HyperLayout

TARGET_H = "H"
TARGET_Z = "z"
GENERATION_BATCH = 8  # genomes generated per batched pass through H (bounds the memory)


class HyperEncoding:
    name = "hyper"

    def __init__(self, architecture: PolicyArchitecture, config: HyperConfig) -> None:
        layout = HyperLayout(architecture, config)
        self.architecture = architecture
        self.config = config
        self.layout = layout
        self.pieces = layout.pieces
        self.n_chunks = layout.n_chunks
        self.h_layers = layout.h_layers
        self.h_size = layout.h_size
        self.direct_biases = layout.direct_biases
        self.direct_size = layout.direct_size
        self.z_start = layout.z_start
        self._genome_size = layout.genome_size
        self._std = self._init_std()

    # -- the genome vector --------------------------------------------------------------

    @property
    def genome_size(self) -> int:
        return self._genome_size

    @property
    def targets(self) -> dict[str, slice]:
        return {TARGET_H: slice(0, self.z_start), TARGET_Z: slice(self.z_start, self.genome_size)}

    @property
    def scale_names(self) -> list[str]:
        return [piece.name for piece in self.pieces]

    def _init_std(self) -> torch.Tensor:
        std = torch.zeros(self.genome_size, dtype=torch.float32)
        last = len(self.h_layers) - 1
        for i, (w0, b0, n_in, _n_out) in enumerate(self.h_layers):
            gain = 1.0 if i == last else math.sqrt(2.0)  # He-normal before a relu
            std[w0:b0] = gain / math.sqrt(n_in)
        std[self.z_start:] = 1.0  # embeddings start as standard normal vectors
        return std

    def init_vector(self, generator: torch.Generator) -> torch.Tensor:
        vector = torch.randn(self.genome_size, generator=generator, dtype=torch.float32)
        return vector.mul_(self._std)

    def parts(self, vector: torch.Tensor) -> dict[str, torch.Tensor]:
        """The genome's parts, for weight statistics."""
        return {TARGET_H: vector[: self.h_size], TARGET_Z: vector[self.z_start:]}

    # -- generating the policy ----------------------------------------------------------

    def init_scales(self, init_vector: torch.Tensor) -> torch.Tensor:
        """Per-piece factors, derived from a lineage's initial genome vector."""
        if self.config.scale_mode == "constant":
            return torch.full((len(self.pieces),), self.config.scale_constant)
        raw = self._generate(init_vector.unsqueeze(0))[0]
        scales = []
        for piece in self.pieces:
            start = piece.first_chunk * self.config.chunk_size
            std = float(raw[start:start + piece.size].double().std(unbiased=False))
            scales.append(piece.target_std / std if std > 0 else 1.0)
        return torch.tensor(scales, dtype=torch.float32)

    def _generate(self, vectors: torch.Tensor) -> torch.Tensor:
        """(k, genome) → (k, n_chunks * chunk_size): H applied to every z, unscaled."""
        k = vectors.shape[0]
        x = vectors[:, self.z_start:].reshape(k, self.n_chunks, self.config.z_dim)
        last = len(self.h_layers) - 1
        for i, (w0, b0, n_in, n_out) in enumerate(self.h_layers):
            weight = vectors[:, w0:b0].reshape(k, n_in, n_out)
            bias = vectors[:, b0:b0 + n_out].reshape(k, 1, n_out)
            x = torch.baddbmm(bias, x, weight)
            if i < last:
                x = torch.relu(x)
        return x.reshape(k, -1)

    def policy_params(self, vectors: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
        """(k, genome) vectors and (k, pieces) scales → (k, policy) weights, batched through H."""
        k = vectors.shape[0]
        out = torch.empty((k, self.architecture.num_params), dtype=torch.float32)
        chunk = self.config.chunk_size
        for start in range(0, k, GENERATION_BATCH):
            stop = min(k, start + GENERATION_BATCH)
            raw = self._generate(vectors[start:stop])
            for p, piece in enumerate(self.pieces):
                src = piece.first_chunk * chunk
                torch.mul(raw[:, src:src + piece.size], scales[start:stop, p:p + 1],
                          out=out[start:stop, piece.policy_start:piece.policy_start + piece.size])
            src = self.h_size
            for policy_start, size in self.direct_biases:
                out[start:stop, policy_start:policy_start + size] = \
                    vectors[start:stop, src:src + size]
                src += size
        return out
