"""The algorithms learn: fixed seeds, each run to a stated threshold within a stated budget,
and a stated number of the seeds must get there (deterministic: the same seeds give the same
count on every run of the suite)."""

import pytest

from worker.evolution import loop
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


@pytest.mark.slow
def test_deep_ga_improves_a_small_population_on_acrobot():
    config = get_preset("cartpole-quick").config.with_overrides({
        "env": {"id": "Acrobot-v1"}, "population_size": 32, "validation_episodes": 5,
        "elite_candidates": 5, "max_generations": 6, "seed": 3})
    reports = list(loop.run(config))
    assert reports[-1].elite_validation_mean > reports[0].summary.median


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
