"""Weight statistics, the paper's main diagnostic: how the (generated) weights are distributed.

For each policy layer's weights, and for HNE also for H's parameters and the z vectors: mean,
std, min, max, quantiles and a histogram with fixed bins. The bins span ±4 reference stds (a
layer's direct-encoding init std; 1 for z), so that generations, encodings and the direct init
distribution (``direct_init_stats``) can be drawn side by side on the same axis.
"""

from __future__ import annotations

import torch

from .architecture import PolicyArchitecture
from .encoding import DirectEncoding, Encoding
from .reports import TensorStats

HISTOGRAM_BINS = 32
HISTOGRAM_HALF_WIDTH_STDS = 4.0
QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)
MAX_QUANTILE_ELEMENTS = 16_000_000  # torch.quantile's limit


def tensor_stats(name: str, values: torch.Tensor, reference_std: float) -> TensorStats:
    x = values.detach().reshape(-1).double()
    half = HISTOGRAM_HALF_WIDTH_STDS * (reference_std if reference_std > 0 else 1.0)
    stride = x.numel() // MAX_QUANTILE_ELEMENTS + 1  # quantiles of an even subsample if huge
    sample = x if stride == 1 else x[::stride]
    q = torch.quantile(sample, torch.tensor(QUANTILES, dtype=torch.float64))
    inside = x[(x >= -half) & (x <= half)]
    counts = torch.histc(inside, bins=HISTOGRAM_BINS, min=-half, max=half)
    return TensorStats(
        name=name, count=x.numel(), mean=float(x.mean()), std=float(x.std(unbiased=False)),
        min=float(x.min()), max=float(x.max()),
        quantiles={f"q{round(p * 100):02d}": float(v) for p, v in zip(QUANTILES, q, strict=True)},
        hist_low=-half, hist_high=half, hist_counts=[int(c) for c in counts],
        underflow=int((x < -half).sum()), overflow=int((x > half).sum()),
    )


def policy_stats(params: torch.Tensor, architecture: PolicyArchitecture) -> list[TensorStats]:
    """Statistics of each layer's weights in one flat policy vector."""
    return [tensor_stats(layer.name, params[w0:b0], layer.init_std)
            for layer, (w0, b0, _end) in zip(architecture.layers, architecture.offsets(),
                                             strict=True)]


def genome_stats(vector: torch.Tensor, encoding: Encoding) -> list[TensorStats]:
    """Statistics of an encoding's own parts (HNE: H and z); none for the direct encoding."""
    out = []
    for name, part in encoding.parts(vector).items():
        reference = 1.0 if name == "z" else float(part.std()) or 1.0
        out.append(tensor_stats(name, part, reference))
    return out


def direct_init_stats(architecture: PolicyArchitecture, init_seed: int) -> list[TensorStats]:
    """The direct encoding's initial distribution of each layer: DNE's side of the comparison."""
    direct = DirectEncoding(architecture)
    vector = direct.init_vector(torch.Generator().manual_seed(init_seed))
    return policy_stats(vector, architecture)
