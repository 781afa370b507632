"""worker/evolution/weight_stats.py: the paper's diagnostic, on tensors whose answers are known."""

from __future__ import annotations

import torch

from tests.factories import make_config
from worker.evolution.architecture import build_architecture
from worker.evolution.weight_stats import (
    HISTOGRAM_BINS,
    HISTOGRAM_HALF_WIDTH_STDS,
    direct_init_stats,
    policy_stats,
    tensor_stats,
)


def test_a_tensors_moments_extremes_and_histogram_are_counted_exactly():
    values = torch.tensor([-9.0, -1.0, 0.0, 1.0, 1.0, 2.0, 9.0])
    stats = tensor_stats("w", values, reference_std=1.0)
    assert (stats.count, stats.min, stats.max) == (7, -9.0, 9.0)
    assert abs(stats.mean - 3.0 / 7) < 1e-12 and abs(stats.std - float(values.double().std(
        unbiased=False))) < 1e-12
    assert (stats.hist_low, stats.hist_high) == (-HISTOGRAM_HALF_WIDTH_STDS,
                                                 HISTOGRAM_HALF_WIDTH_STDS)
    assert (stats.underflow, stats.overflow) == (1, 1)  # -9 and 9 fall outside ±4 stds
    assert len(stats.hist_counts) == HISTOGRAM_BINS and sum(stats.hist_counts) == 5
    assert stats.quantiles["q50"] == 1.0


def test_the_bins_scale_with_the_reference_std():
    stats = tensor_stats("w", torch.zeros(10), reference_std=0.25)
    assert stats.hist_high == 0.25 * HISTOGRAM_HALF_WIDTH_STDS and stats.std == 0.0


def test_the_direct_init_has_each_layers_init_std_and_is_the_same_for_a_seed():
    architecture = build_architecture(make_config(env={"id": "LunarLander-v3"}))
    stats = direct_init_stats(architecture, init_seed=5)
    assert [s.name for s in stats] == [layer.name for layer in architecture.layers]
    for layer, s in zip(architecture.layers, stats, strict=True):
        assert abs(s.std - layer.init_std) < 0.1 * layer.init_std and abs(s.mean) < 0.1
    assert stats == direct_init_stats(architecture, init_seed=5)
    assert stats != direct_init_stats(architecture, init_seed=6)
    assert policy_stats(torch.zeros(architecture.num_params), architecture)[0].max == 0.0
