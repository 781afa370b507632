"""HNE mutated in the policy's terms (hyper.mutation_scale): H- and z-mutations move the
generated layers as far as a DNE mutation moves the direct ones, the sigma used is stored in
the seed list, and 'absolute' (every stored config without the field) is unchanged."""

from __future__ import annotations

import statistics

import pytest
import torch

from tests.factories import make_atari_config, make_config
from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.decoding import Decoder
from worker.evolution.encoding import build_encoding
from worker.evolution.evaluation import Evaluator
from worker.evolution.genome import Genome
from worker.evolution.init_diagnostics import initial_policies
from worker.evolution.mutation_scale import (
    SIGNIFICANT_DIGITS,
    dne_step,
    policy_sigmas,
    probe_steps,
    target_sigmas,
)

CHECK_SEEDS = [901, 902, 903, 904]  # not the derivation's probe seeds: an independent check
INIT_SEEDS = range(5)


def _lunar(**hyper) -> RunConfig:
    return make_config(env={"id": "LunarLander-v3"}, encoding="hyper", sigma=0.02,
                       hyper=hyper)


def _frostbite(**hyper) -> RunConfig:
    return make_atari_config(encoding="hyper", hyper=hyper)


def _step_ratios(config: RunConfig, init_seed: int) -> dict[str, float]:
    """Each target's median relative step at the sigma the config gives it, ÷ DNE's."""
    encoding = build_encoding(config)
    vector = encoding.init_vector(torch.Generator().manual_seed(init_seed))
    scales = encoding.init_scales(vector)
    sigmas = target_sigmas(config, encoding, init_seed)
    wanted = dne_step(encoding.architecture, config.sigma)
    return {t: statistics.median(statistics.median(steps) for steps in probe_steps(
        encoding, vector, scales, t, s, CHECK_SEEDS)) / wanted for t, s in sigmas.items()}


@pytest.mark.parametrize("config", [_lunar, _frostbite], ids=["lunarlander-mlp", "nature-dqn"])
def test_under_the_policy_rule_h_and_z_steps_are_within_half_and_twice_a_dne_step(config):
    for init_seed in INIT_SEEDS:
        ratios = _step_ratios(config(mutation_scale="policy"), init_seed)
        assert all(0.5 <= r <= 2.0 for r in ratios.values()), (init_seed, ratios)


@pytest.mark.parametrize("config", [_lunar, _frostbite], ids=["lunarlander-mlp", "nature-dqn"])
def test_under_the_absolute_rule_a_z_step_is_under_a_fifth_of_a_dne_step(config):
    for init_seed in INIT_SEEDS:
        ratios = _step_ratios(config(mutation_scale="absolute"), init_seed)
        assert ratios["z"] < 0.2, (init_seed, ratios)


def test_a_stored_config_without_the_field_keeps_the_absolute_rule_and_a_new_one_is_policy():
    stored = _lunar().model_dump(mode="json")
    del stored["hyper"]["mutation_scale"]
    assert RunConfig.from_stored(stored).hyper.mutation_scale == "absolute"
    assert _lunar().hyper.mutation_scale == "policy"


def test_the_derived_sigmas_are_a_pure_rounded_function_of_the_lineage():
    encoding = build_encoding(_lunar())
    first = policy_sigmas(encoding, 11, 0.02)
    assert first == policy_sigmas(build_encoding(_lunar()), 11, 0.02)
    assert first != policy_sigmas(encoding, 12, 0.02)
    for value in first.values():
        assert value == float(f"{value:.{SIGNIFICANT_DIGITS}g}")


def test_children_carry_their_lineages_sigma_and_decode_without_the_rule():
    """The sigma used is in the seed list: a genome of a 'policy' run decodes to the same
    vector under a config that says 'absolute' (decoding never re-derives a sigma)."""
    config = _lunar(mutation_scale="policy").with_overrides(
        {"population_size": 12, "truncation": 3})
    algorithm = build_algorithm(config)
    state = algorithm.init()
    children, _ = algorithm.next_population(
        state.model_copy(update={"fitness": [float(i) for i in range(12)]}), state.population[0])
    encoding = algorithm.encoding
    for child in children[1:]:
        mutation = child.mutations[-1]
        assert mutation.sigma == policy_sigmas(encoding, child.init_seed, 0.02)[mutation.target]
    old = Decoder(build_encoding(config.with_overrides({"hyper": {"mutation_scale": "absolute"}})))
    for child in children[1:]:
        round_trip = Genome.from_json(child.to_json())
        assert torch.equal(Decoder(encoding).decode(round_trip), old.decode(round_trip))


def test_explicit_sigma_h_and_sigma_z_win_over_the_rule():
    config = _lunar(mutation_scale="policy", sigma_z=0.3)
    sigmas = target_sigmas(config, build_encoding(config), 5)
    assert sigmas["z"] == 0.3
    assert sigmas["H"] == policy_sigmas(build_encoding(config), 5, 0.02)["H"]


def test_hyper_es_scales_each_parts_noise_and_mirrors_it():
    config = _lunar(mutation_scale="policy").with_overrides(
        {"algorithm": "es", "population_size": 4, "es": {"sigma": 0.05}})
    es = build_algorithm(config)
    state = es.init()
    wanted = policy_sigmas(es.encoding, es.init_seed, 0.05)
    plus, minus = es.perturbation(state, 0, +1), es.perturbation(state, 0, -1)
    assert {m.target: m.sigma for m in plus.mutations} == wanted
    assert {m.target: -m.sigma for m in minus.mutations} == wanted
    absolute = build_algorithm(config.with_overrides({"hyper": {"mutation_scale": "absolute"}}))
    assert {m.sigma for m in absolute.perturbation(absolute.init(), 0, +1).mutations} == {0.05}


def _steps(config: RunConfig):
    population = build_algorithm(config).init().population
    return initial_policies(Evaluator(config, vectorised_env=False), population,
                            config.seed)


def test_the_probe_measures_each_kinds_step_and_warns_when_they_differ():
    policy, absolute = _steps(_lunar()), _steps(_lunar(mutation_scale="absolute"))
    assert set(policy.mutation_steps.ratio) == {"H", "z"}
    assert all(0.5 <= r <= 2.0 for r in policy.mutation_steps.ratio.values())
    assert not [w for w in policy.warnings() if "mutation_steps" in w]
    assert absolute.mutation_steps.ratio["z"] < 0.2
    assert absolute.mutation_steps.sigmas == {"H": 0.02, "z": 0.02}
    warned = [w for w in absolute.warnings() if "mutation_steps" in w]
    assert any("a z-mutation" in w for w in warned), warned
    assert [layer.name for layer in policy.mutation_steps.layers] == ["fc1", "fc2", "out"]


def test_the_probe_gives_dne_its_own_step_and_random_search_none():
    direct = _steps(make_config(env={"id": "LunarLander-v3"}, sigma=0.02))
    expected = dne_step(build_encoding(make_config(env={"id": "LunarLander-v3"})).architecture,
                        0.02)
    assert direct.mutation_steps.ratio == {}
    assert abs(direct.mutation_steps.median["dne"] / expected - 1) < 0.15
    assert _steps(make_config(algorithm="rs")).mutation_steps is None

