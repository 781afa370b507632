"""What a policy does with its inputs before any evolution: the figures that showed HNE's
initial Nature-DQNs press one button whatever the screen (docs/RESULTS.md).

Three per-policy figures, all pure functions of the weights and a few observations:
- per layer, how alike the layer's chunks of ``chunk`` weights are (the mean correlation over
  pairs of chunks; independently drawn weights give 0, relu hypernetworks about 0.5);
- per layer, the mean absolute pre-activation on the observations (DNE's init gives 0.3-0.5;
  far above 1, tanh saturates and the layer reads the same whatever the input);
- the distinct actions picked over the observations (1: a single-action policy).
The paper's authors checked such things by hand ("weights on average in the hundreds").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from .architecture import PolicyArchitecture
from .policies import PolicyBatch


@dataclass(frozen=True)
class PolicyProbe:
    """One policy's figures (per-layer lists run first layer to last)."""

    chunk_correlation: list[float]  # NaN for a layer of fewer than two chunks
    mean_abs_preactivation: list[float]
    distinct_actions: int
    output_ratio: float  # outputs' spread across observations ÷ across actions


def chunk_correlation(weights: torch.Tensor, size: int) -> float:
    """Mean Pearson correlation over all pairs of the tensor's whole ``size``-weight chunks."""
    n = weights.numel() // size
    if n < 2 or size < 2:
        return math.nan
    chunks = weights[: n * size].reshape(n, size).double()
    chunks = chunks - chunks.mean(1, keepdim=True)
    norms = chunks.norm(dim=1, keepdim=True)
    chunks = chunks / torch.where(norms > 0, norms, torch.ones_like(norms))
    c = chunks @ chunks.T
    return float((c.sum() - c.diagonal().sum()) / (n * (n - 1)))


def probe(architecture: PolicyArchitecture, params: torch.Tensor, observations: np.ndarray,
          chunk: int) -> PolicyProbe:
    """Show one policy (its flat weights) every observation and measure it."""
    policy = PolicyBatch(architecture, 1, torch.device("cpu"))
    policy.set_row(0, params)
    actions, layers = [], []
    for observation in observations:
        pre: list[torch.Tensor] = []
        out = policy.forward(observation[None], pre)
        actions.append(int(out.argmax(dim=1)[0]))
        layers.append([p.reshape(-1) for p in pre])
    per_layer = [torch.stack([obs[i] for obs in layers]) for i in range(len(layers[0]))]
    output = per_layer[-1]  # (observations, actions)
    across_actions = float(output.mean(dim=0).std()) if output.shape[1] > 1 else 0.0
    spread = float(output.std(dim=0).mean())
    return PolicyProbe(
        chunk_correlation=[chunk_correlation(params[w0:b0], chunk)
                           for w0, b0, _ in architecture.offsets()],
        mean_abs_preactivation=[float(p.abs().mean()) for p in per_layer],
        distinct_actions=len(set(actions)),
        output_ratio=spread / across_actions if across_actions > 0 else math.inf,
    )
