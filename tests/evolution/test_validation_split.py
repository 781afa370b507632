"""C and E sized to the population when unset, episode caps per env, and the cost estimate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from worker.evolution import loop
from worker.evolution.config import RunConfig, auto_validation
from worker.evolution.cost import estimate
from worker.evolution.episode_priors import length_ratio, prior
from worker.evolution.evaluation import Evaluator
from worker.evolution.reports import GenerationReport

UNMEASURED = "ALE/Pong-v5"  # no episode prior: training and validation episodes count alike
FIXTURES = Path(__file__).parents[1] / "fixtures" / "elites"


@pytest.mark.parametrize(("population", "split"), [(64, (3, 5)), (256, (5, 14)),
                                                   (1000, (10, 30))])
def test_unset_candidates_and_episodes_follow_the_population(population, split):
    config = RunConfig(env={"id": UNMEASURED}, population_size=population, truncation=10)
    assert config.validation_split == split == auto_validation(population)
    c, e = split
    share = (c + 1) * e / (population + (c + 1) * e)  # a quarter of the episodes, about
    assert 0.2 <= share <= 0.26
    stored = config.resolved()
    assert (stored.elite_candidates, stored.validation_episodes) == split


def test_unset_episodes_also_follow_the_envs_measured_episode_lengths():
    # CartPole's elite candidates play ~6x longer than the average individual: fewer episodes.
    ratio = length_ratio("CartPole-v1")
    assert prior("CartPole-v1") is not None and ratio < 0.5
    config = RunConfig(env={"id": "CartPole-v1"}, population_size=1000)
    c, e = config.validation_split
    assert c == 10 and e == max(3, int(1000 * ratio / (3 * 11)))
    assert auto_validation(12) == (1, 3)  # never fewer than 3 episodes for the elite's mean


def test_explicit_candidates_and_episodes_are_never_changed():
    for c, e in ((1, 1), (7, 2), (10, 30), (60, 500)):
        config = RunConfig(population_size=64, elite_candidates=c, validation_episodes=e,
                           env={"backend": "gymnasium"})
        assert config.validation_split == (c, e)
        assert config.resolved().model_dump() == config.model_dump()
    only_c = RunConfig(env={"id": UNMEASURED}, population_size=256, elite_candidates=2)
    assert only_c.validation_split == (2, 256 // 9)


def test_stored_configs_written_before_auto_keep_their_candidates_and_episodes():
    for path in FIXTURES.glob("*.json"):
        if path.name in ("digests.json", "replays.json"):
            continue
        stored = json.loads(path.read_text())["config"]
        config = RunConfig.from_stored(stored)
        assert config.validation_split == (stored["elite_candidates"],
                                           stored["validation_episodes"])
        assert config.env.max_episode_frames == stored["env"]["max_episode_frames"]


def test_a_new_biped_run_gets_the_envs_episode_cap_unless_it_sets_one():
    walker = RunConfig(env={"id": "BipedalWalker-v3"}, population_size=16, truncation=4)
    assert walker.env.max_episode_frames is None and walker.env.step_limit == 1600
    assert walker.resolved().env.max_episode_frames == 1000
    assert walker.resolved().env.step_limit == 1000
    own = walker.with_overrides({"env": {"max_episode_frames": 1600}}).resolved()
    assert own.env.max_episode_frames == 1600
    assert RunConfig().resolved().env.max_episode_frames is None  # CartPole: no default cap


def test_the_estimate_counts_each_phases_episodes():
    config = RunConfig(env={"id": UNMEASURED}, population_size=64, truncation=10,
                       episodes_per_individual=2, test_episodes=7, max_generations=9)
    cost = estimate(config)
    c, e = config.validation_split
    assert (cost.evaluation.episodes, cost.validation.episodes, cost.test.episodes) == (
        128, c * e, 7)
    assert cost.generations == 9 and cost.total_frames == 9 * cost.generation_frames
    assert cost.basis.startswith("rough") and cost.generation_wall_s is None
    timed = estimate(config, frames_per_second=1000.0, workers=2)
    assert timed.generation_wall_s == pytest.approx(cost.generation_frames / 2000)
    # Beside 3 other active runs, this one gets a quarter of the 2 workers.
    shared = estimate(config, frames_per_second=1000.0, workers=2, sharing_runs=3)
    assert shared.generation_wall_s == pytest.approx(cost.generation_frames / 500)


def test_the_estimate_warns_of_validation_above_half_and_of_a_budget_short_of_a_generation():
    heavy = RunConfig(env={"id": "CartPole-v1"}, population_size=64, elite_candidates=10,
                      validation_episodes=30)
    assert estimate(heavy).warnings[0].startswith("validation_episodes: validation would take")
    assert estimate(RunConfig(env={"id": "CartPole-v1"}, population_size=64)).warnings == []
    short = RunConfig(env={"id": "LunarLander-v3"}, max_frames=100)
    assert any(w.startswith("max_frames: 100 frames do not reach one generation")
               for w in estimate(short).warnings)
    assert estimate(short).generations == 1


@pytest.mark.parametrize("env", ["CartPole-v1", "LunarLander-v3"])
def test_the_estimate_is_within_a_fifth_of_a_real_generation_0(env):
    config = RunConfig(env={"id": env}, population_size=64, seed=11).resolved()
    report = next(r for r in loop.run(config.with_overrides({"max_generations": 1}),
                                      Evaluator(config)) if isinstance(r, GenerationReport))
    cost = estimate(config)
    assert abs(cost.generation_frames - report.frames_generation) <= 0.2 * report.frames_generation
