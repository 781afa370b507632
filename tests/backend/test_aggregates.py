"""backend.aggregates: rliable's IQM, probability of improvement and performance profiles, per
environment and across environments on normalised scores; intervals only where valid."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rliable import library, metrics

from backend.aggregates import (
    MIN_RUNS_FOR_BOOTSTRAP,
    _improvement,
    _iqm,
    across_environments,
    aggregate,
    normalised,
    per_environment,
)


def scores(seed: int, groups: dict[str, tuple[float, float]], n: int) -> dict[str, list[float]]:
    rng = np.random.default_rng(seed)
    return {g: rng.normal(mean, sd, n).tolist() for g, (mean, sd) in groups.items()}


@pytest.mark.parametrize("shape", [(3, 1), (5, 2), (10, 3), (7, 4)])
def test_the_fast_statistics_are_rliables_own_numbers(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    x, y = rng.normal(size=shape), rng.normal(size=shape).round(0)
    assert _iqm(x) == pytest.approx(metrics.aggregate_iqm(x), rel=1e-12)
    assert _improvement(x.round(0), y) == pytest.approx(
        metrics.probability_of_improvement(x.round(0), y), rel=1e-12)


def test_few_runs_get_point_estimates_and_say_why_there_is_no_interval() -> None:
    result = per_environment({"CartPole-v1": scores(0, {"a": (400, 50), "b": (300, 50)}, 5)})
    env = result["CartPole-v1"]
    assert env["iqm"]["a"]["ci_low"] is None and env["ci_method"] is None
    assert f"from {MIN_RUNS_FOR_BOOTSTRAP}" in env["ci_note"]
    assert env["iqm"]["a"]["value"] == metrics.aggregate_iqm(
        np.asarray(scores(0, {"a": (400, 50), "b": (300, 50)}, 5)["a"]))
    json.dumps(result, allow_nan=False)


def test_intervals_are_rliables_stratified_bootstrap_and_deterministic() -> None:
    matrices = {g: np.asarray(v)[:, None] for g, v in
                scores(1, {"a": (1.0, 1.0), "b": (0.0, 1.0)}, 12).items()}
    taus = np.linspace(-2, 3, 11)
    first, again = aggregate(matrices, taus), aggregate(matrices, taus)
    assert first == again
    np.random.seed(0)
    _, expected = library.get_interval_estimates(
        matrices, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=2000)
    assert first["iqm"]["a"]["ci_low"] == pytest.approx(expected["a"][0][0], rel=1e-12)
    assert first["iqm"]["a"]["ci_low"] < first["iqm"]["a"]["value"] < first["iqm"]["a"]["ci_high"]
    assert first["improvement"][0]["ci_low"] <= first["improvement"][0]["p"]


def test_the_global_random_state_is_left_as_it_was() -> None:
    np.random.seed(123)
    expected = np.random.random()
    np.random.seed(123)
    aggregate({g: np.asarray(v)[:, None] for g, v in
               scores(2, {"a": (0, 1), "b": (0, 1)}, 12).items()}, np.linspace(-1, 1, 3))
    assert np.random.random() == expected


def test_profiles_count_the_fraction_of_runs_above_each_threshold() -> None:
    result = aggregate({"a": np.array([[1.0], [2.0], [3.0], [4.0]])}, np.array([0.0, 2.0, 4.0]))
    assert result["profile"]["groups"]["a"] == [1.0, 0.5, 0.0]


def test_scores_normalise_to_zero_at_random_and_one_at_the_reference() -> None:
    assert normalised("CartPole-v1", [25.0, 475.0]).tolist() == [0.0, 1.0]
    assert normalised("ALE/Frostbite-v5", [65.2, 4334.7]).tolist() == [0.0, 1.0]
    assert normalised("Pendulum-v1", [0.0]) is None  # no solved threshold to anchor it


def test_across_environments_uses_anchored_envs_with_every_group_and_equal_counts() -> None:
    by_env = {"CartPole-v1": {**scores(3, {"a": (400, 30), "b": (200, 30)}, 6),
                              "c": [300.0, 310.0]},
              "Acrobot-v1": scores(4, {"a": (-120, 10), "b": (-300, 10)}, 5),
              "Pendulum-v1": scores(5, {"a": (-200, 10), "b": (-900, 10)}, 5)}
    result = across_environments(by_env)
    assert result["environments"] == ["Acrobot-v1", "CartPole-v1"]
    assert list(result["iqm"]) == ["a", "b"]  # c was only run on CartPole
    assert result["runs_per_environment"] == 5
    assert "Pendulum-v1" in result["note"] and "5 run(s)" in result["note"]
    assert "not run on every environment: c" in result["note"]
    assert result["ci_method"] is not None  # 5 runs x 2 environments = 10 scores per group
    assert result["improvement"][0]["p"] == 1.0
    assert across_environments({"CartPole-v1": by_env["CartPole-v1"]}) is None
    json.dumps(result, allow_nan=False)
