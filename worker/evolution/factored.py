"""HNE's factored forward: a generated dense layer applied without forming its weights.

Every chunk H generates is linear in what enters H's last layer: chunk c of a layer is
``s * (h_c @ W_L + b_L)``, with ``h_c`` H's last hidden vector for ``z_c`` (for the 'linear'
form H is affine as a whole, so the chunk is ``s * (z_c @ M + a)`` with ``M = W_1 ... W_L``).
Writing ``g_c = [h_c, 1]`` (or ``[z_c, 1]``) and ``R = s * [W_L; b_L]`` (or ``s * [M; a]``),
every weight of the layer is ``g_c @ R[:, p]`` for its chunk c and its place p in the chunk,
and a layer's output ``y = x @ W`` regroups as a product with the g's and then with R:

- 'cols' (``n_out`` a multiple of the chunk size C): input row i holds chunks
  ``i*q .. i*q+q-1`` (``q = n_out / C``), so ``u = x @ G`` with G the g's as an
  ``(n_in, q*w)`` matrix, and the output's j-th block of C is ``u_j @ R``;
- 'rows' (C a multiple of ``n_out``): chunk c holds input rows ``c*r .. c*r+r-1``
  (``r = C / n_out``), so ``u = X^T @ G`` with X the input, zero-padded, as an ``(n, r)``
  matrix and G the g's as ``(n, w)``, and ``y = flat(u) @ R'`` with R' R regrouped to
  ``(r*w, n_out)``.

A layer whose output width and chunk size divide neither way is generated as before. On the
Nature-DQN (linear H: z 32, chunk 256) the dense layer's 1.6M weights become a 3,136 x 66
matrix and a 33 x 256 one: a step of a policy reads 7.5x fewer numbers from memory, and a
child's decode no longer multiplies 6,272 chunks through H's last layer. The sums run in
another order than ``x @ W``, so returns differ from the materialised forward in the last bits:
it is the run's ``hyper.forward``, and a run stored without it is materialised. The idea of
acting with the hypernetwork's factors rather than its output is the low-rank view of
hypernetworks (Ha, Dai & Le 2016, section 3.1: "the weight matrix is a linear combination of
the rows of W_out"; the same factorisation as in LoRA, Hu et al. 2021, where ``x @ (A @ B)``
is computed as ``(x @ A) @ B``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import torch

from .architecture import PolicyArchitecture
from .hyper_layout import HyperLayout

COLS, ROWS = "cols", "rows"


@dataclass(frozen=True)
class FactoredLayer:
    """One dense layer computed through its factors ``G`` (left) and ``R`` (right)."""

    mode: Literal["cols", "rows"]
    n_in: int
    n_out: int
    chunk: int
    width: int  # w: the length of each g_c (H's last input, plus 1 for its bias)
    first_chunk: int
    n_chunks: int
    piece: int  # index of the layer's weight piece (its scale)

    @property
    def group(self) -> int:
        """q (chunks per input row, 'cols') or r (input rows per chunk, 'rows')."""
        return self.n_out // self.chunk if self.mode == COLS else self.chunk // self.n_out

    @property
    def left_shape(self) -> tuple[int, int]:
        if self.mode == COLS:
            return (self.n_in, self.group * self.width)
        return (self.n_chunks, self.width)

    @property
    def right_shape(self) -> tuple[int, int]:
        if self.mode == COLS:
            return (self.width, self.chunk)
        return (self.group * self.width, self.n_out)

    @property
    def size(self) -> int:
        return math.prod(self.left_shape) + math.prod(self.right_shape)


def plan(architecture: PolicyArchitecture, layout: HyperLayout) -> dict[int, FactoredLayer]:
    """The dense layers whose weights can be factored, by layer index."""
    pieces = {piece.name: (i, piece) for i, piece in enumerate(layout.pieces)}
    # What enters H's last layer: z itself once a linear H is collapsed to one affine map.
    width = (layout.z_dim if layout.config.form == "linear" else layout.hidden_sizes[-1]) + 1
    out: dict[int, FactoredLayer] = {}
    for index, layer in enumerate(architecture.layers):
        if layer.kind != "dense":
            continue
        p, piece = pieces[f"{layer.name}.weight"]
        n_in, n_out = layer.weight_shape
        chunk = layout.chunk_size
        if n_out % chunk == 0:
            mode = COLS
        elif chunk % n_out == 0:
            mode = ROWS
        else:
            continue
        out[index] = FactoredLayer(mode, n_in, n_out, chunk, width, piece.first_chunk,
                                   piece.n_chunks, p)
    return out


def forward_offsets(architecture: PolicyArchitecture, layers: dict[int, FactoredLayer]
                    ) -> list[tuple[int, int, int]]:
    """(weight start, bias start, end) of each layer in a forward vector: a factored layer's
    "weight" is its G then its R, the others' are their weights."""
    out, start = [], 0
    for index, layer in enumerate(architecture.layers):
        size = layers[index].size if index in layers else layer.weight_size
        out.append((start, start + size, start + size + layer.n_out))
        start += size + layer.n_out
    return out


def factors(inputs: torch.Tensor, last_weight: torch.Tensor, last_bias: torch.Tensor,
            scales: torch.Tensor, layers: dict[int, FactoredLayer]
            ) -> dict[int, tuple[torch.Tensor, torch.Tensor]]:
    """Each factored layer's (G, R) for k genomes: ``inputs`` (k, n_chunks, w - 1) is what
    enters H's last (or, collapsed, only) layer for every chunk, ``last_weight`` (k, w - 1, C)
    and ``last_bias`` (k, C) that layer, ``scales`` (k, pieces) the lineages' factors."""
    k = inputs.shape[0]
    ones = inputs.new_ones((k, inputs.shape[1], 1))
    g = torch.cat([inputs, ones], dim=2)  # (k, n_chunks, w)
    last = torch.cat([last_weight, last_bias.unsqueeze(1)], dim=1)  # (k, w, C)
    out = {}
    for index, f in layers.items():
        rows = g[:, f.first_chunk:f.first_chunk + f.n_chunks]
        right = last * scales[:, f.piece].view(k, 1, 1)
        if f.mode == COLS:
            left = rows.reshape(k, *f.left_shape)
        else:
            left = rows
            right = right.view(k, f.width, f.group, f.n_out).transpose(1, 2) \
                .reshape(k, *f.right_shape)
        out[index] = (left, right)
    return out


def apply(x: torch.Tensor, left: torch.Tensor, right: torch.Tensor, f: FactoredLayer,
          by_row: bool) -> torch.Tensor:
    """``x @ W`` (k rows of different policies) from W's factors; without the bias. With
    ``by_row`` (the big layers), ``left`` is stored transposed and every row is its own
    products, so a row's bits cannot depend on the rows beside it; otherwise the products are
    batched (``bmm`` sums each row in an order that does not depend on k)."""
    k = x.shape[0]
    if f.mode == ROWS:
        pad = f.n_chunks * f.group - f.n_in
        if pad:
            x = torch.cat([x, x.new_zeros((k, pad))], dim=1)
        xt = x.view(k, f.n_chunks, f.group).transpose(1, 2)  # (k, r, n)
    if by_row:
        y = x.new_empty((k, f.n_out))
        for r in range(k):
            if f.mode == COLS:
                u = torch.mv(left[r], x[r]).view(f.group, f.width)
                torch.mm(u, right[r], out=y[r].view(f.group, f.chunk))
            else:
                u = torch.mm(left[r], xt[r].t()).t().reshape(1, -1)  # left: (w, n)
                torch.mm(u, right[r], out=y[r].view(1, f.n_out))
        return y
    if f.mode == COLS:
        u = torch.bmm(x.unsqueeze(1), left).view(k, f.group, f.width)
        return torch.bmm(u, right).reshape(k, f.n_out)
    u = torch.bmm(xt, left).reshape(k, 1, f.group * f.width)
    return torch.bmm(u, right).reshape(k, f.n_out)
