"""Generation 0's probe: what the initial policies do with their inputs, per run."""

from __future__ import annotations

import pytest
import torch

from tests.factories import make_config
from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import LEGACY_HYPER
from worker.evolution.evaluation import Evaluator
from worker.evolution.init_diagnostics import (
    PROBE_OBSERVATIONS,
    PROBED_POLICIES,
    chunk_correlation,
    initial_policies,
    observations,
)


def _probe(config):
    return initial_policies(Evaluator(config, vectorised_env=False),
                            build_algorithm(config).init().population, config.seed)


def test_chunk_correlation_is_the_mean_over_every_pair_of_chunks():
    g = torch.Generator().manual_seed(3)
    weights = torch.randn(640, generator=g) + torch.linspace(0, 2, 640)
    chunks = weights.reshape(10, 64).double()
    pairs = [torch.corrcoef(torch.stack([chunks[i], chunks[j]]))[0, 1]
             for i in range(10) for j in range(10) if i != j]
    assert abs(chunk_correlation(weights, 64) - float(sum(pairs) / len(pairs))) < 1e-12
    assert abs(chunk_correlation(weights.reshape(10, 64)[0].repeat(8), 64) - 1.0) < 1e-12


def test_observations_are_a_pure_function_of_the_env_and_seed():
    config = make_config(env={"id": "LunarLander-v3"})
    first = observations(config.env, 5, 8)
    assert first.shape == (8, 8)
    assert (observations(config.env, 5, 8) == first).all()
    assert not (observations(config.env, 6, 8) == first).all()


def test_the_probe_is_the_same_whoever_computes_it_and_differs_between_seeds():
    config = make_config(env={"id": "LunarLander-v3"}, population_size=20)
    probe = _probe(config)
    assert probe == _probe(config)
    assert probe != _probe(config.with_overrides({"seed": config.seed + 1}))
    assert (probe.policies, probe.observations) == (PROBED_POLICIES, PROBE_OBSERVATIONS)
    assert [layer.name for layer in probe.layers] == ["fc1", "fc2", "out"]
    assert probe.single_action is not None and 0 <= probe.single_action <= PROBED_POLICIES


def test_the_probe_tells_the_relu_hypernetworks_repeated_chunks_from_the_default_form():
    lunar = make_config(env={"id": "LunarLander-v3"}, encoding="hyper")
    relu = _probe(lunar.with_overrides({"hyper": LEGACY_HYPER}))
    default = _probe(lunar)
    hidden = slice(0, 2)  # the 8-64 and 64-64 layers; the output layer has too few chunks
    assert all(0.4 <= layer.chunk_correlation <= 0.6 for layer in relu.layers[hidden])
    assert all(abs(layer.chunk_correlation) <= 0.1 for layer in default.layers[hidden])


def test_a_continuous_policy_is_probed_without_an_action_count():
    probe = _probe(make_config(env={"id": "Pendulum-v1"}, encoding="hyper"))
    assert probe.single_action is None and probe.distinct_actions is None
    assert all(layer.mean_abs_preactivation > 0 for layer in probe.layers)


def test_a_population_smaller_than_the_probe_is_probed_whole():
    config = make_config(population_size=5, truncation=2, elite_candidates=2)
    assert _probe(config).policies == 5


@pytest.mark.parametrize(("overrides", "count"), [
    ({"env": {"id": "MinAtar/SpaceInvaders-v1"}, "encoding": "hyper"}, 33),  # a last block of 1
    ({"env": {"id": "MinAtar/SpaceInvaders-v1"}}, 37),  # of 5
    # A 600x600 layer is stored output-major and computed row by row (ROW_MAJOR_MIN_WEIGHTS).
    ({"env": {"id": "LunarLander-v3"}, "policy": {"hidden_sizes": [600, 600]}}, 12),
    ({"env": {"id": "LunarLander-v3"}, "numerics": "legacy"}, 12),
])
def test_probing_in_blocks_gives_the_bits_of_one_observation_at_a_time(overrides, count):
    """The probe shows the observations to full blocks of copies of the policy (the last one
    padded): its figures are those of the policy shown each observation by itself."""
    from worker.evolution.init_diagnostics import probe
    from worker.evolution.policies import PolicyBatch

    config = make_config(**overrides)
    evaluator = Evaluator(config, vectorised_env=False)
    params = evaluator.decoder.policy_params(build_algorithm(config).init().population[:1])[0]
    arch = evaluator.architecture
    screens = observations(config.env, 5, count)
    alone = PolicyBatch(arch, 1, torch.device("cpu"), numerics=config.numerics)
    alone.set_row(0, params)
    per_layer, actions = [], []
    for screen in screens:
        pre: list[torch.Tensor] = []
        actions.append(int(alone.forward(screen[None], pre).argmax(dim=1)[0]))
        per_layer.append([p.reshape(-1) for p in pre])
    layers = [torch.stack([obs[i] for obs in per_layer]) for i in range(len(per_layer[0]))]
    found = probe(arch, params, screens, 64, config.numerics)
    assert found.mean_abs_preactivation == [float(p.abs().mean()) for p in layers]
    assert found.distinct_actions == len(set(actions))
    output = layers[-1]  # which observation gave which outputs
    assert found.output_ratio == float(output.std(dim=0).mean()) / float(output.mean(dim=0).std())
