"""Policy networks, laid out as one flat parameter vector, and their batched forward.

A genome decodes to a flat float32 vector; ``PolicyArchitecture`` says which slice is which
layer. ``PolicyBatch`` holds the weights of many *different* policies side by side so that one
step of all their episodes is one batched matrix product per dense layer (``baddbmm``) and one
grouped convolution per conv layer, never a Python loop over individuals.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F

from .config import RunConfig
from .environments import EnvSpec, get_spec

# Nature-DQN (Mnih et al. 2015): conv 32 8x8/4, 64 4x4/2, 64 3x3/1, dense 512, one output/action.
NATURE_CONVS = ((32, 8, 4), (64, 4, 2), (64, 3, 1))
NATURE_DENSE = 512


@dataclass(frozen=True)
class LayerSpec:
    """One layer: its weight shape as the forward uses it, and the std of its initialisation."""

    name: str
    kind: Literal["dense", "conv"]
    weight_shape: tuple[int, ...]  # dense: (in, out); conv: (out, in, kh, kw)
    stride: int
    init_std: float

    @property
    def n_out(self) -> int:
        return self.weight_shape[1] if self.kind == "dense" else self.weight_shape[0]

    @property
    def weight_size(self) -> int:
        return math.prod(self.weight_shape)

    @property
    def size(self) -> int:
        return self.weight_size + self.n_out


@dataclass(frozen=True)
class PolicyArchitecture:
    """The layers of one policy, its action head and its flat parameter layout."""

    kind: Literal["mlp", "nature_cnn"]
    layers: tuple[LayerSpec, ...]
    activation: Literal["tanh", "relu"]
    discrete: bool
    action_size: int
    action_low: float
    action_high: float
    observation_shape: tuple[int, ...]

    @property
    def num_params(self) -> int:
        return sum(layer.size for layer in self.layers)

    def offsets(self) -> list[tuple[int, int, int]]:
        """(weight start, bias start, end) of each layer in the flat vector."""
        out, start = [], 0
        for layer in self.layers:
            out.append((start, start + layer.weight_size, start + layer.size))
            start += layer.size
        return out

    def layer_sizes(self) -> dict[str, int]:
        return {layer.name: layer.size for layer in self.layers}

    def init_std_vector(self) -> torch.Tensor:
        """Per-parameter init std: ``init_std`` on weights, 0 on biases (biases start at 0)."""
        std = torch.zeros(self.num_params, dtype=torch.float32)
        for layer, (w0, b0, _end) in zip(self.layers, self.offsets(), strict=True):
            std[w0:b0] = layer.init_std
        return std


def build_architecture(config: RunConfig) -> PolicyArchitecture:
    """The policy a config asks for, sized to its environment's spaces."""
    spec = get_spec(config.env.id)
    if config.policy_kind == "nature_cnn":
        return _nature_cnn(spec)
    return _mlp(spec, config.policy.hidden_sizes, config.policy.activation)


def _init_std(fan_in: int, activation: str) -> float:
    # LeCun-normal for tanh, He-normal for relu: layer outputs keep roughly unit scale.
    gain = math.sqrt(2.0) if activation == "relu" else 1.0
    return gain / math.sqrt(fan_in)


def _mlp(spec: EnvSpec, hidden: tuple[int, ...], activation: Literal["tanh", "relu"]
         ) -> PolicyArchitecture:
    widths = [spec.observation_shape[0], *hidden, spec.action_size]
    layers = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(widths)):
        last = i == len(widths) - 2
        name = "out" if last else f"fc{i + 1}"
        std = _init_std(n_in, "tanh" if last else activation)
        layers.append(LayerSpec(name, "dense", (n_in, n_out), 1, std))
    return PolicyArchitecture("mlp", tuple(layers), activation, spec.discrete, spec.action_size,
                              spec.action_low, spec.action_high, spec.observation_shape)


def _nature_cnn(spec: EnvSpec) -> PolicyArchitecture:
    channels, size, _ = spec.observation_shape
    layers = []
    for i, (n_out, kernel, stride) in enumerate(NATURE_CONVS):
        fan_in = channels * kernel * kernel
        layers.append(LayerSpec(f"conv{i + 1}", "conv", (n_out, channels, kernel, kernel),
                                stride, _init_std(fan_in, "relu")))
        channels, size = n_out, (size - kernel) // stride + 1
    flat = channels * size * size
    layers.append(LayerSpec("dense", "dense", (flat, NATURE_DENSE), 1, _init_std(flat, "relu")))
    layers.append(LayerSpec("out", "dense", (NATURE_DENSE, spec.action_size), 1,
                            _init_std(NATURE_DENSE, "tanh")))
    return PolicyArchitecture("nature_cnn", tuple(layers), "relu", True, spec.action_size,
                              spec.action_low, spec.action_high, spec.observation_shape)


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
            if i < n_layers - 1:
                x = torch.tanh(x) if self.arch.activation == "tanh" else torch.relu(x)
        return self._head(x)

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

