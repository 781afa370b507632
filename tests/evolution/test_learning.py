"""The algorithms learn: fixed seeds, each run to a stated threshold within a stated budget,
and a stated number of the seeds must get there (deterministic: the same seeds give the same
count on every run of the suite).

CartPole is solved by random search too (5 of 5 seeds in docs/RESULTS.md): its tests show that
each algorithm and encoding runs to a solution end to end, not that it learns. The LunarLander
test is the one random search fails: its assertion holds for the Deep GA and not for random
search on the same seeds and frames, and the test checks both."""

import pytest

from worker.evolution import loop
from worker.evolution.config import RunConfig
from worker.evolution.presets import get_preset

SOLVED = 475.0


def _generations_to_solve(config, limit: int) -> int | None:
    for report in loop.run(config.with_overrides({"max_generations": limit})):
        if report.elite_validation_mean >= SOLVED:
            return report.generation
    return None


@pytest.mark.slow
def test_deep_ga_solves_cartpole_within_30_generations_for_4_of_5_seeds():
    base = get_preset("cartpole-quick").config
    assert (base.population_size, base.truncation) == (64, 10)
    solved = [_generations_to_solve(base.with_overrides({"seed": s}), 30) for s in range(1, 6)]
    assert sum(g is not None for g in solved) >= 4, solved


def _recent_elite_level(algorithm: str, seed: int) -> float:
    """The elite's validation mean averaged over a LunarLander run's last five generations (one
    elite's five validation episodes are noisy; five elites' are a level), at 140,000 frames."""
    config = RunConfig.model_validate({
        "env": {"id": "LunarLander-v3"}, "algorithm": algorithm, "population_size": 64,
        "truncation": 10, "sigma": 0.05, "elite_candidates": 5, "validation_episodes": 5,
        "max_generations": 1_000, "max_frames": 140_000, "seed": seed})
    reports = list(loop.run(config))
    return sum(r.elite_validation_mean for r in reports[-5:]) / 5


@pytest.mark.slow
def test_the_deep_ga_lands_above_zero_where_random_search_on_the_same_frames_does_not():
    """A random lander scores about -190 (bench/random_scores.py). Within 140,000 frames the
    Deep GA's elites hold a level above 0 on both seeds (129.1 and 26.2); random search, which
    samples a fresh population every generation, finds lucky elites but holds no level (its
    elites here: -37.8 and -93.4). The RS half is the control: without it this test could pass
    for any method.

    Over 60 s: four runs of 140,000 LunarLander frames. The budget is the least of 100,000,
    120,000, 140,000 and 200,000 (tried) at which both margins hold by 25 points or more: at
    200,000 (this test's budget before) the levels were 145.4, 34.5 and -73.8, -95.7; at
    120,000 and at 100,000 random search's first seed is at -11.6 and -12.7, too close to
    zero to call it no level."""
    ga = [_recent_elite_level("ga", seed) for seed in (1, 2)]
    rs = [_recent_elite_level("rs", seed) for seed in (1, 2)]
    assert min(ga) > 0 >= max(rs), (ga, rs)


def test_random_search_runs_end_to_end_with_the_same_reports():
    config = get_preset("cartpole-rs").config.with_overrides({"max_generations": 3, "seed": 2})
    reports = list(loop.run(config))
    assert [r.generation for r in reports] == [0, 1, 2]
    assert all(r.algorithm == "rs" and len(r.fitness) == 64 for r in reports)
    assert reports[-1].done and reports[-1].frames_total > 0


@pytest.mark.slow
def test_hne_ga_solves_cartpole_within_50_generations_for_3_of_5_seeds():
    base = get_preset("cartpole-quick").config.with_overrides({"encoding": "hyper"})
    solved = [_generations_to_solve(base.with_overrides({"seed": s}), 50) for s in range(1, 6)]
    assert sum(g is not None for g in solved) >= 3, solved


@pytest.mark.slow
def test_openai_es_solves_cartpole_within_50_generations_for_5_of_5_seeds():
    """The issue's bar is 4 of 5 seeds at 475 or more; the generation at which each seed first
    gets there is pinned exactly (the preset: N = 40, sigma 0.1, Adam 0.05, E = 5)."""
    base = get_preset("cartpole-es").config
    solved = [_generations_to_solve(base.with_overrides({"seed": s}), 50) for s in range(1, 6)]
    assert solved == [10, 10, 10, 0, 10]
