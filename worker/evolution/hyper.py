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

``form``: why the default is not relu. A chunk is ``W_out h(z) + b_out``; for one H the
correlation of two chunks is the cosine between ``h(z)`` and ``h(z')``, which for relu layers
and independent z follows the arc-cosine kernel (Cho & Saul 2009): about 1/pi after one layer,
0.49 after two, whatever the scales. The shared part ``W_out E[h]`` repeats in every chunk, and
a dense unit summing 3,136 such inputs saturates (docs/RESULTS.md, "What the initial policies
do with their inputs"). An odd activation (tanh) or none (Ha, Dai & Le's two linear layers, as
in hardmaru's static hypernetwork notebook) has ``E[h] = 0`` for symmetric z, so chunks start
uncorrelated. Hidden weights are drawn with the gain of their activation (He et al. 2015 for
relu, 5/3 for tanh as in ``torch.nn.init.calculate_gain``, 1 for linear) over sqrt(fan in);
the output layer's spread does not matter, since the auto scale rescales each layer (a
variance-matching scheme in the spirit of Chang, Flokas & Lipson 2020, "Principled weight
initialization for hypernetworks", whose hyperfan formulas assume a separate head per layer
and so, as hypnettorch notes, do not apply to a head shared by all chunks).
"""

from __future__ import annotations

import math

import torch

from . import factored
from .architecture import PolicyArchitecture
from .config import HyperConfig
from .hyper_layout import GeneratedPiece, HyperLayout

TARGET_H = "H"
TARGET_Z = "z"
GENERATION_BATCH = 8  # genomes generated per batched pass through H (bounds the memory)
HIDDEN_GAIN = {"relu": math.sqrt(2.0), "tanh": 5.0 / 3.0, "linear": 1.0}
ACTIVATION = {"relu": torch.relu, "tanh": torch.tanh, "linear": None}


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
        # forward 'factored': the dense layers H generates are applied through its factors.
        self.factored = (factored.plan(architecture, layout)
                         if config.forward == "factored" else {})
        self.forward_offsets = factored.forward_offsets(architecture, self.factored)
        self.forward_size = self.forward_offsets[-1][2]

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
            gain = 1.0 if i == last else HIDDEN_GAIN[self.config.form]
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
            start = piece.first_chunk * self.layout.chunk_size
            std = float(raw[start:start + piece.size].double().std(unbiased=False))
            scales.append(piece.target_std / std if std > 0 else 1.0)
        return torch.tensor(scales, dtype=torch.float32)

    def _generate(self, vectors: torch.Tensor, chunks: slice = slice(None)) -> torch.Tensor:
        """(k, genome) → (k, n * chunk_size): H applied to the z of ``chunks``, unscaled."""
        k = vectors.shape[0]
        x = vectors[:, self.z_start:].reshape(k, self.n_chunks, self.layout.z_dim)[:, chunks]
        last = len(self.h_layers) - 1
        activation = ACTIVATION[self.config.form]
        for i, (w0, b0, n_in, n_out) in enumerate(self.h_layers):
            weight = vectors[:, w0:b0].reshape(k, n_in, n_out)
            bias = vectors[:, b0:b0 + n_out].reshape(k, 1, n_out)
            x = torch.baddbmm(bias, x, weight)
            if i < last and activation is not None:
                x = activation(x)
        return x.reshape(k, -1)

    def _last_layer(self, vectors: torch.Tensor
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """What enters H's last layer for every chunk, and that layer's weight and bias; a
        linear H is first collapsed to one affine map of z (``factored.py``)."""
        k = vectors.shape[0]
        x = vectors[:, self.z_start:].reshape(k, self.n_chunks, self.layout.z_dim)
        layers = [(vectors[:, w0:b0].reshape(k, n_in, n_out), vectors[:, b0:b0 + n_out])
                  for w0, b0, n_in, n_out in self.h_layers]
        if self.config.form == "linear":
            weight, bias = layers[0]
            for w, b in layers[1:]:
                weight = torch.bmm(weight, w)
                bias = torch.baddbmm(b.unsqueeze(1), bias.unsqueeze(1), w).squeeze(1)
            return x, weight, bias
        activation = ACTIVATION[self.config.form]
        for w, b in layers[:-1]:
            x = activation(torch.baddbmm(b.unsqueeze(1), x, w))
        return x, *layers[-1]

    def policy_params(self, vectors: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
        """(k, genome) vectors and (k, pieces) scales → (k, policy) weights, batched through H."""
        k = vectors.shape[0]
        out = torch.empty((k, self.architecture.num_params), dtype=torch.float32)
        chunk = self.layout.chunk_size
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

    def forward_params(self, vectors: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
        """(k, genome) → (k, forward size): what the policy's forward reads. Under
        ``forward: factored`` each factored layer's G and R stand where its weights would
        (``factored.forward_offsets``); every other tensor is generated as
        ``policy_params`` generates it."""
        if not self.factored:
            return self.policy_params(vectors, scales)
        k = vectors.shape[0]
        offsets = self.architecture.offsets()
        out = torch.empty((k, self.forward_size), dtype=torch.float32)
        for start in range(0, k, GENERATION_BATCH):
            stop = min(k, start + GENERATION_BATCH)
            rows, batch_scales = vectors[start:stop], scales[start:stop]
            for index, (left, right) in factored.factors(
                    *self._last_layer(rows), batch_scales, self.factored).items():
                w0 = self.forward_offsets[index][0]
                out[start:stop, w0:w0 + left[0].numel()] = left.reshape(stop - start, -1)
                out[start:stop, w0 + left[0].numel():self.forward_offsets[index][1]] = \
                    right.reshape(stop - start, -1)
            for p, piece in enumerate(self.pieces):
                layer, is_bias = self._piece_layer(piece, offsets)
                if layer in self.factored and not is_bias:
                    continue
                raw = self._generate(rows, slice(piece.first_chunk,
                                                 piece.first_chunk + piece.n_chunks))
                dst = self.forward_offsets[layer][1 if is_bias else 0]
                torch.mul(raw[:, :piece.size], batch_scales[:, p:p + 1],
                          out=out[start:stop, dst:dst + piece.size])
            src = self.h_size
            for policy_start, size in self.direct_biases:
                layer, _ = self._piece_layer(policy_start, offsets)
                dst = self.forward_offsets[layer][1]
                out[start:stop, dst:dst + size] = rows[:, src:src + size]
                src += size
        return out

    @staticmethod
    def _piece_layer(piece: GeneratedPiece | int,
                     offsets: list[tuple[int, int, int]]) -> tuple[int, bool]:
        """The layer a policy tensor (a piece, or a start in the flat vector) belongs to, and
        whether it is that layer's bias."""
        start = piece if isinstance(piece, int) else piece.policy_start
        for index, (w0, b0, end) in enumerate(offsets):
            if w0 <= start < end:
                return index, start >= b0
        raise ValueError(f"no layer holds policy position {start}")
