"""The batched forward of many different policies.

``PolicyBatch`` holds the weights of many *different* policies side by side so that one step of
all their episodes is one batched matrix product per dense layer (``baddbmm``) and one grouped
convolution per conv layer, never a Python loop over individuals.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from .architecture import PolicyArchitecture, build_architecture

__all__ = ["PolicyArchitecture", "PolicyBatch", "build_architecture", "init_std_vector"]


def init_std_vector(arch: PolicyArchitecture) -> torch.Tensor:
    """Per-parameter init std: ``init_std`` on weights, 0 on biases (biases start at 0)."""
    std = torch.zeros(arch.num_params, dtype=torch.float32)
    for layer, (w0, b0, _end) in zip(arch.layers, arch.offsets(), strict=True):
        std[w0:b0] = layer.init_std
    return std


class PolicyBatch:
    """The weights of up to ``capacity`` different policies, one row each, and their forward."""

    def __init__(self, arch: PolicyArchitecture, capacity: int, device: torch.device) -> None:
        self.arch = arch
        self.device = device
        self._offsets = arch.offsets()
        self.weights = [torch.zeros((capacity, *layer.weight_shape), device=device)
                        for layer in arch.layers]
        self.biases = [torch.zeros((capacity, layer.n_out), device=device)
                       for layer in arch.layers]

    @property
    def capacity(self) -> int:
        return self.weights[0].shape[0]

    def set_row(self, row: int, params: torch.Tensor) -> None:
        """Copy one policy's flat parameters into ``row``."""
        for layer, (w0, b0, end), w, b in zip(self.arch.layers, self._offsets, self.weights,
                                               self.biases, strict=True):
            w[row].copy_(params[w0:b0].view(layer.weight_shape))
            b[row].copy_(params[b0:end])

    def keep_rows(self, rows: np.ndarray) -> None:
        """Compact to the given rows (in that order); the others are dropped."""
        index = torch.as_tensor(rows, dtype=torch.long, device=self.device)
        self.weights = [w.index_select(0, index) for w in self.weights]
        self.biases = [b.index_select(0, index) for b in self.biases]

    @torch.no_grad()
    def act(self, observations: np.ndarray) -> np.ndarray:
        """Actions of every row for its own observation (row i reads observations[i])."""
        return self._head(self.forward(observations))

    @torch.no_grad()
    def forward(self, observations: np.ndarray,
                pre_activations: list[torch.Tensor] | None = None) -> torch.Tensor:
        """The last layer's outputs of every row; with ``pre_activations`` given, each layer's
        output before its nonlinearity is appended to it (for diagnostics of what a policy's
        layers do, e.g. bench/hne_initial_policies.py)."""
        x = torch.from_numpy(np.ascontiguousarray(observations)).to(self.device)
        x = x.float() / 255.0 if x.dtype == torch.uint8 else x.float()
        k = x.shape[0]
        n_layers = len(self.arch.layers)
        for i, (layer, w, b) in enumerate(zip(self.arch.layers, self.weights, self.biases,
                                               strict=True)):
            if layer.kind == "conv":
                channels = x.shape[1]
                y = F.conv2d(x.reshape(1, k * channels, *x.shape[2:]),
                             w.reshape(k * layer.n_out, *layer.weight_shape[1:]),
                             b.reshape(-1), stride=layer.stride, groups=k)
                x = y.view(k, layer.n_out, *y.shape[2:])
            else:
                x = _dense(x.reshape(k, -1), w, b)
            if pre_activations is not None:
                pre_activations.append(x)
            if i < n_layers - 1:
                x = torch.tanh(x) if self.arch.activation == "tanh" else torch.relu(x)
        return x

    def _head(self, out: torch.Tensor) -> np.ndarray:
        if self.arch.discrete:
            return out.argmax(dim=1).cpu().numpy()
        low, high = self.arch.action_low, self.arch.action_high
        return (low + (torch.tanh(out) + 1.0) * (0.5 * (high - low))).cpu().numpy()


NARROW = 8  # layers with at most this many inputs skip the batched matmul


def _dense(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Row r: ``x[r] @ w[r] + b[r]``, for k rows of different weights at once.

    ``baddbmm`` runs k matrix-vector products; for layers with very few inputs (CartPole's 4)
    its per-matrix overhead dominates, so those are a few whole-batch multiply-adds instead, in
    input order. Neither path's summation order depends on k, so a row's result is the same
    whichever other rows share the batch (tests pin this).
    """
    n_in = w.shape[1]
    if n_in <= NARROW:
        y = torch.addcmul(b, x[:, 0:1], w[:, 0])
        for i in range(1, n_in):
            y.addcmul_(x[:, i:i + 1], w[:, i])
        return y
    return torch.baddbmm(b.unsqueeze(1), x.unsqueeze(1), w).squeeze(1)

