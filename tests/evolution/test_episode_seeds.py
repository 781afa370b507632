"""worker.evolution.episode_seeds: the seeds a run plays, and a test of any generation's elite
on seeds that none of the episodes that chose it used."""

from __future__ import annotations

import pytest

from worker.evolution import episode_seeds, seeding
from worker.evolution.algorithms import build_algorithm
from worker.evolution.ask_tell import Phase
from worker.evolution.checkpoints import MemoryCheckpoints
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator
from worker.evolution.loop import evaluate_task

TINY = {"env": {"id": "CartPole-v1", "max_episode_frames": 30}, "population_size": 6,
        "truncation": 2, "elite_candidates": 2, "validation_episodes": 3,
        "episodes_per_individual": 2, "max_generations": 3, "test_episodes": 2, "seed": 5}


def _played(config: RunConfig) -> dict[int, set[int]]:
    """Every seed the algorithm asked to be played in training or validation, by generation:
    the run driven phase by phase as the queue drives it."""
    evaluator, checkpoints = Evaluator(config), MemoryCheckpoints()
    evaluator.decoder.checkpoints = checkpoints  # an ES mean is a stored vector
    algorithm = build_algorithm(config, evaluator.encoding, checkpoints)
    state, played = algorithm.init(), {}
    try:
        while not state.done:
            task = algorithm.ask(state)
            if task.phase in (Phase.EVALUATE, Phase.VALIDATE):
                played.setdefault(task.generation, set()).update(
                    s for row in task.seeds for s in row)
            state, _ = algorithm.tell(state, task, evaluate_task(evaluator, task, 64))
    finally:
        evaluator.close()
    return played


@pytest.mark.parametrize("algorithm", ["ga", "rs", "es"])
def test_selection_seeds_are_exactly_the_training_and_validation_episodes_the_run_played(
        algorithm):
    config = RunConfig.model_validate({**TINY, "algorithm": algorithm})
    played = _played(config)
    assert sorted(played) == [0, 1, 2]
    for g in played:
        assert episode_seeds.selection_seeds(config, g) == set().union(
            *(played[k] for k in range(g + 1))), g


def test_an_elite_test_draws_fresh_seeds_per_generation_disjoint_from_what_chose_the_elite():
    config = RunConfig.model_validate({**TINY, "population_size": 64, "max_generations": 200})
    first = episode_seeds.elite_test_seeds(config, 150, 100)
    assert first == episode_seeds.elite_test_seeds(config, 150, 100)  # a pure function
    assert len(set(first)) == 100
    assert not set(first) & episode_seeds.selection_seeds(config, 150)
    assert not set(first) & set(episode_seeds.final_test_seeds(config))
    other = episode_seeds.elite_test_seeds(config, 151, 100)
    assert not set(first) & set(other)  # another generation, other episodes
    assert episode_seeds.elite_test_seeds(config, 150, 10) == first[:10]  # a prefix


def test_a_draw_that_collides_with_a_selection_seed_or_an_earlier_draw_is_skipped():
    config = RunConfig.model_validate(TINY)
    raw = [seeding.env_seed(config.seed, seeding.PURPOSE_ELITE_TEST, 2, k) for k in range(6)]
    assert raw == episode_seeds.elite_test_seeds(config, 2, 6, exclude=set())
    # Planted: the first and the third draws are seeds that chose the elite.
    planted = episode_seeds.elite_test_seeds(config, 2, 4, exclude={raw[0], raw[2]})
    assert planted == [raw[1], raw[3], raw[4], raw[5]]


def test_collisions_of_31_bit_seeds_are_real_at_the_lab_s_sizes():
    """Why the exclusion is needed at all: distinct coordinates do give equal seeds."""
    config = RunConfig.model_validate({**TINY, "population_size": 256,
                                       "episodes_per_individual": 1})
    drawn = [s for g in range(500) for row in episode_seeds.training_rows(config, g)
             for s in row]
    assert len(drawn) - len(set(drawn)) > 0
