"""OpenAI-ES: mirrored seed-named perturbations, centred ranks, Adam, explicit state."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from tests.factories import make_config
from worker.evolution import loop
from worker.evolution.algorithms import build_algorithm
from worker.evolution.ask_tell import Phase
from worker.evolution.checkpoints import MemoryCheckpoints
from worker.evolution.decoding import Decoder
from worker.evolution.evaluation import EvaluationResult, Evaluator
from worker.evolution.genome import Genome
from worker.evolution.openai_es import ESState, OpenAIES, centred_ranks

ES = {"algorithm": "es", "population_size": 8, "es": {"sigma": 0.1, "learning_rate": 0.05}}


def _config(**overrides):
    return make_config(**{**ES, **overrides})


def _timeless(reports) -> list[dict]:
    return [r.model_dump(exclude={"evaluation_wall_s", "validation_wall_s", "decode_wall_s",
                                  "wall_s"}) for r in reports]


def test_the_registry_builds_openai_es_for_algorithm_es():
    assert isinstance(build_algorithm(_config()), OpenAIES)


def test_an_odd_population_is_refused_at_population_size():
    with pytest.raises(ValueError, match="population_size"):
        _config(population_size=7)


def test_mirrored_samples_are_plus_and_minus_the_same_seeds_noise():
    config = _config()
    checkpoints = MemoryCheckpoints()
    es = OpenAIES(config, checkpoints=checkpoints)
    state = es.init()
    task = es.ask(state)
    assert len(task.genomes) == 8
    for pair in range(4):
        plus, minus = task.genomes[2 * pair], task.genomes[2 * pair + 1]
        assert plus.base == minus.base == state.mean
        assert [(m.seed, m.target) for m in plus.mutations] == [
            (m.seed, m.target) for m in minus.mutations]
        assert [m.sigma for m in plus.mutations] == [0.1] and [
            m.sigma for m in minus.mutations] == [-0.1]
        assert task.seeds[2 * pair] == task.seeds[2 * pair + 1]  # the same episodes
    # Around a zero mean the two decode to exact negatives: ±(σ ε) of one draw of ε.
    zero = checkpoints.put(torch.zeros(es.encoding.genome_size))
    decoder = Decoder(es.encoding, checkpoints=checkpoints)
    plus, minus = (Genome(1, task.genomes[0].mutations[:1][0:0], zero).mutate(
        task.genomes[0].mutations[0].seed, s, "theta") for s in (0.1, -0.1))
    assert torch.equal(decoder.decode(plus), -decoder.decode(minus))
    assert len({g.mutations[0].seed for g in task.genomes}) == 4


def test_centred_ranks_match_a_hand_computation():
    # Sorted: 1 (index 1) rank 0, the two 2s by position (indices 2, 3), 3 (index 0) rank 3.
    assert centred_ranks([3.0, 1.0, 2.0, 2.0]).tolist() == [r / 3 - 0.5 for r in (3, 0, 1, 2)]


def test_the_gradient_estimate_and_adam_step_match_a_hand_computation():
    config = _config(population_size=4, es={"sigma": 0.1, "learning_rate": 0.05,
                                            "weight_decay": 0.01})
    es = OpenAIES(config)
    state = es.init().model_copy(update={"fitness": [1.0, 3.0, 2.0, 0.0],
                                         "phase": Phase.VALIDATE})
    u = centred_ranks(state.fitness)  # [-1/6, 0.5, 1/6, -0.5]
    eps = [torch.randn(es.encoding.genome_size, generator=torch.Generator().manual_seed(
        es.perturbation(state, pair, 1).mutations[0].seed)) for pair in range(2)]
    expected = ((u[0] - u[1]) / 4) * eps[0].double() + ((u[2] - u[3]) / 4) * eps[1].double()
    assert torch.allclose(es.gradient(state).double(), expected, atol=1e-6)
    theta = es.checkpoints.get(state.mean)
    stats, moved = es.update(state)
    g = 0.01 * theta.double() - expected
    # Adam's first step: m̂ = g, v̂ = g², so the step is -lr g / (|g| + eps) = -lr sign(g).
    step = es.checkpoints.get(moved["mean"]).double() - theta.double()
    a = 0.05 * np.sqrt(1 - 0.999) / (1 - 0.9)
    m, v = 0.1 * g, 0.001 * g * g
    assert torch.allclose(step, -a * m / (v.sqrt() + 1e-8), atol=1e-6)
    assert moved["adam_step"] == 1
    assert stats["update_ratio"] == pytest.approx(
        float(step.norm() / theta.double().norm()), rel=1e-4)


def test_same_seed_same_run_bit_for_bit_and_another_seed_another_run():
    first, second = (_timeless(loop.run(_config(seed=3))) for _ in range(2))
    assert first == second
    assert _timeless(loop.run(_config(seed=4)))[0]["fitness"] != first[0]["fitness"]


def test_the_state_round_trips_through_json_and_resumes_mid_generation_identically():
    config = _config(seed=5, max_generations=4, test_episodes=3)
    checkpoints = MemoryCheckpoints()
    saved: list[str] = []
    whole = _timeless(loop.run(config, checkpoints=checkpoints,
                               on_state=lambda s: saved.append(json.dumps(
                                   s.model_dump(mode="json")))))
    # A state saved mid-generation (after evaluate, before validate) of generation 2.
    mid = next(s for s in saved if json.loads(s)["phase"] == "validate"
               and json.loads(s)["generation"] == 2)
    state = build_algorithm(config).load_state(json.loads(mid))
    assert isinstance(state, ESState) and state.model_dump(mode="json") == json.loads(mid)
    resumed = _timeless(loop.run(config, state=state, checkpoints=MemoryCheckpoints(
        checkpoints.blobs)))
    assert resumed == whole[2:]


def test_the_mean_is_the_elite_validated_every_generation_and_counted_in_the_budget():
    config = _config(seed=6, max_generations=3, validation_episodes=4)
    reports = list(loop.run(config))
    for report in reports:
        genome = Genome.from_dict(report.elite)
        assert genome.base is not None and genome.mutations == ()
        assert report.elite_index == -1 and len(report.elite_validation_returns) == 4
        assert report.frames_generation == report.frames_evaluation + report.frames_validation
    assert [r.algorithm_stats.keys() for r in reports[:-1]] == [
        {"grad_norm", "update_ratio", "mean_norm"}] * 2
    assert reports[-1].algorithm_stats == {}  # no update after the last mean
    assert len({r.elite["base"] for r in reports}) == 3


def test_hyper_es_perturbs_h_and_z_and_reports_the_hnes_diagnostics():
    config = _config(seed=8, encoding="hyper", max_generations=2)
    es = build_algorithm(config)
    genome = es.ask(es.init()).genomes[0]
    assert [m.target for m in genome.mutations] == list(es.encoding.targets) == ["H", "z"]
    reports = list(loop.run(config))
    assert reports[0].genome_size < reports[0].policy_params
    assert reports[0].genome_stats and reports[0].weight_stats and reports[0].layer_scales


def test_a_tell_that_does_not_answer_the_pending_phase_is_refused():
    from worker.evolution.exceptions import AlgorithmStateError

    es = OpenAIES(_config())
    state = es.init()
    task = es.ask(state)
    wrong = EvaluationResult(returns=[[1.0]], frames=1, steps=1, wall_s=0.0, decode_s=0.0,
                             lengths=[[1]])
    with pytest.raises(AlgorithmStateError):
        es.tell(state, task, wrong)
    evaluator = Evaluator(_config())
    evaluator.decoder.checkpoints = es.checkpoints
    result = evaluator.evaluate(task.genomes, task.seeds)
    state, _ = es.tell(state, task, result)
    with pytest.raises(AlgorithmStateError):
        es.tell(state, task, result)
