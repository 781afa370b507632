"""worker/evolution/reports.py: the records a generation yields, and what a probe warns of."""

from __future__ import annotations

from worker.evolution.reports import (
    CORRELATED_CHUNKS,
    SATURATED,
    FitnessSummary,
    InitialPolicies,
    LayerProbe,
)


def test_a_fitness_summary_has_the_populations_exact_moments_and_quantiles():
    summary = FitnessSummary.of([float(v) for v in range(21)])  # 0, 1, ..., 20
    assert (summary.min, summary.max, summary.mean, summary.median) == (0.0, 20.0, 10.0, 10.0)
    assert (summary.q05, summary.q25, summary.q75, summary.q95) == (1.0, 5.0, 15.0, 19.0)
    assert isinstance(summary.std, float) and abs(summary.std - 6.0553) < 1e-4


def _probe(correlation: float, pre: float, single: int | None) -> InitialPolicies:
    layers = [LayerProbe(name="fc1", chunk_correlation=correlation, mean_abs_preactivation=pre),
              LayerProbe(name="out", chunk_correlation=None, mean_abs_preactivation=50.0)]
    return InitialPolicies(policies=12, observations=32, chunk_size=32, layers=layers,
                           single_action=single, distinct_actions=2, output_ratio=0.5)


def test_a_probe_warns_only_past_its_thresholds_and_never_of_the_logits():
    assert _probe(CORRELATED_CHUNKS, SATURATED, 6).warnings() == []  # at the bounds: fine
    found = _probe(CORRELATED_CHUNKS + 0.01, SATURATED + 0.1, 7).warnings(relu_hyper=True)
    assert [w.split(" ")[1:5] for w in found] == [
        ["the", "chunks", "of", "layer(s)"], ["layer(s)", "fc1", "have", "mean"],
        ["7", "of", "12", "probed"]]
    assert "hyper.form 'linear'" in found[0]
    assert "hyper.form" not in _probe(0.9, 0.1, None).warnings()[0]
    assert _probe(0.0, 0.1, None).warnings() == []  # continuous actions: no count to judge
