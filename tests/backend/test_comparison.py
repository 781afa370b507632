"""backend.comparison: curves on a common frame grid, bootstrap bands, final-score tests.

Expected values are exact or worked out by hand where the statistics allow it; where they
do not (p-values), the result is checked against the scipy call it is documented to wrap.
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any

import numpy as np
import pytest
from scipy import stats

from backend.comparison import (
    DEFAULT_GRID_POINTS,
    ComparisonError,
    bootstrap_ci,
    compare_final_scores,
    final_score_table,
    frames_grid,
    group_curves,
    resample,
)

JSON_TYPES = (dict, list, str, int, float, bool, type(None))


def curve(frames: list[float], scores: list[float]) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(frames), np.asarray(scores)


def assert_plain_json(value: Any) -> None:
    """Only built-in JSON types (np.float64 subclasses float, so check the exact type), and
    no NaN or infinity anywhere."""
    json.dumps(value, allow_nan=False)
    stack = [value]
    while stack:
        item = stack.pop()
        assert type(item) in JSON_TYPES, f"{type(item)} in output"
        if isinstance(item, dict):
            assert all(type(key) is str for key in item)
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)


# --- frames_grid ---------------------------------------------------------------------------


def test_grid_spans_largest_first_frame_to_smallest_last_frame() -> None:
    runs = [curve([0, 100, 200, 300], [0, 1, 2, 3]), curve([50, 150, 250], [0, 1, 2])]
    grid = frames_grid(runs)
    assert grid.dtype == np.int64
    assert grid[0] == 50 and grid[-1] == 250
    assert grid.size == DEFAULT_GRID_POINTS
    assert np.all(np.diff(grid) > 0)


def test_grid_is_linearly_spaced_with_the_requested_points() -> None:
    runs = [curve([0, 100, 200, 300], [0, 1, 2, 3]), curve([50, 150, 250], [0, 1, 2])]
    assert frames_grid(runs, points=5).tolist() == [50, 100, 150, 200, 250]


def test_grid_drops_duplicate_frames_when_range_is_narrower_than_points() -> None:
    runs = [curve([0, 10], [0, 1]), curve([5, 8], [0, 1])]
    assert frames_grid(runs, points=200).tolist() == [5, 6, 7, 8]


def test_grid_is_the_single_shared_frame_when_runs_only_touch() -> None:
    runs = [curve([0, 10], [0, 1]), curve([10, 20], [0, 1])]
    assert frames_grid(runs).tolist() == [10]


def test_grid_raises_when_runs_share_no_frame_range() -> None:
    runs = [curve([0, 100], [0, 1]), curve([200, 300], [0, 1])]
    with pytest.raises(ComparisonError, match="no common frame range"):
        frames_grid(runs)


def test_grid_raises_for_no_runs() -> None:
    with pytest.raises(ComparisonError):
        frames_grid([])


def test_comparison_error_is_a_value_error() -> None:
    assert issubclass(ComparisonError, ValueError)


def test_grid_rejects_frames_that_do_not_strictly_increase() -> None:
    with pytest.raises(ComparisonError, match="strictly increasing"):
        frames_grid([curve([0, 10, 10], [0, 1, 2])])


# --- resample ------------------------------------------------------------------------------


def test_resample_takes_last_point_at_or_before_each_grid_value() -> None:
    # The later elite validates worse (5 then 3): a step function keeps 3, not the best so far.
    frames, scores = curve([10, 20, 40], [1.0, 5.0, 3.0])
    grid = np.array([10, 15, 20, 39, 40, 100])
    assert resample(frames, scores, grid).tolist() == [1.0, 1.0, 5.0, 5.0, 3.0, 3.0]


def test_resample_raises_for_grid_before_first_point() -> None:
    frames, scores = curve([10, 20], [1.0, 2.0])
    with pytest.raises(ComparisonError, match="before the curve's first point"):
        resample(frames, scores, np.array([5, 10]))


# --- bootstrap_ci --------------------------------------------------------------------------


def test_bootstrap_is_deterministic_for_a_seed() -> None:
    samples = np.random.default_rng(1).normal(size=(12, 4))
    first = bootstrap_ci(samples, seed=7)
    second = bootstrap_ci(samples, seed=7)
    other = bootstrap_ci(samples, seed=8)
    assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
    assert not np.array_equal(first[0], other[0])


def test_bootstrap_ci_contains_the_mean() -> None:
    samples = np.random.default_rng(2).exponential(size=30)
    low, high = bootstrap_ci(samples)
    assert low < samples.mean() < high


def test_bootstrap_ci_narrows_with_more_data() -> None:
    rng = np.random.default_rng(3)
    few_low, few_high = bootstrap_ci(rng.normal(size=10))
    many_low, many_high = bootstrap_ci(rng.normal(size=1000))
    assert many_high - many_low < (few_high - few_low) / 3


def test_bootstrap_ci_of_two_points_spans_both() -> None:
    # Resampled means of [0, 1] are 0, 0.5, 1 with probability 1/4, 1/2, 1/4: the 2.5% and
    # 97.5% percentiles of 2000 draws are the extremes.
    low, high = bootstrap_ci(np.array([0.0, 1.0]))
    assert (float(low), float(high)) == (0.0, 1.0)


def test_bootstrap_ci_collapses_to_a_single_sample() -> None:
    low, high = bootstrap_ci(np.array([[3.5, -1.0, 0.1]]))
    assert low.tolist() == [3.5, -1.0, 0.1]
    assert high.tolist() == [3.5, -1.0, 0.1]


def test_bootstrap_ci_of_constant_samples_is_exactly_the_constant() -> None:
    low, high = bootstrap_ci(np.full(7, 0.1))
    assert float(low) == 0.1 and float(high) == 0.1


def test_bootstrap_axis_selects_the_sample_dimension() -> None:
    samples = np.random.default_rng(4).normal(size=(6, 3))
    along_rows = bootstrap_ci(samples, axis=0)
    along_columns = bootstrap_ci(samples.T, axis=1)
    assert np.allclose(along_rows[0], along_columns[0])
    assert np.allclose(along_rows[1], along_columns[1])


# --- group_curves --------------------------------------------------------------------------


def test_group_curves_averages_step_curves_on_the_common_grid() -> None:
    result = group_curves(
        {
            "y": [curve([0, 5, 10], [1.0, 1.0, 1.0])],
            "x": [curve([0, 10], [0.0, 2.0]), curve([0, 10], [2.0, 4.0])],
        },
        points=3,
    )
    assert result["frames"] == [0, 5, 10]
    assert list(result["groups"]) == ["x", "y"]
    assert result["groups"]["x"]["runs"] == 2
    assert result["groups"]["x"]["mean"] == [1.0, 1.0, 3.0]
    assert result["groups"]["y"]["ci_low"] == result["groups"]["y"]["ci_high"] == [1.0] * 3
    low, high = result["groups"]["x"]["ci_low"], result["groups"]["x"]["ci_high"]
    assert all(lo <= m <= hi for lo, m, hi in zip(low, [1.0, 1.0, 3.0], high, strict=True))
    assert_plain_json(result)


def test_group_curves_raises_naming_an_empty_group() -> None:
    with pytest.raises(ComparisonError, match="'empty'"):
        group_curves({"full": [curve([0, 1], [0, 1])], "empty": []})


# --- compare_final_scores ------------------------------------------------------------------


def test_welch_matches_scipy_and_cohens_d_matches_hand_computation() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 6.0]
    result = compare_final_scores(a, b, "welch")
    expected = stats.ttest_ind(a, b, equal_var=False)
    assert result["statistic"] == float(expected.statistic)
    assert result["p_value"] == float(expected.pvalue)
    # means 3 and 4, variances 2.5 and 4: pooled variance (4·2.5 + 2·4) / 6 = 3.
    assert result["effect_size"] == pytest.approx(-1 / math.sqrt(3), rel=1e-12)
    assert result["effect_size_name"] == "cohens_d"
    assert (result["mean_a"], result["mean_b"], result["n_a"], result["n_b"]) == (3.0, 4.0, 5, 3)
    assert result["note"] is None


def test_welch_statistic_equals_analytic_t_for_equal_variances() -> None:
    # (3 − 5) / sqrt(2.5/5 + 2.5/5) = −2 with 8 degrees of freedom.
    result = compare_final_scores([1, 2, 3, 4, 5], [3, 4, 5, 6, 7], "welch")
    assert result["statistic"] == pytest.approx(-2.0, rel=1e-12)
    assert result["p_value"] == pytest.approx(2 * stats.t.cdf(-2.0, 8), rel=1e-9)


def test_welch_with_one_constant_group_is_finite_and_silent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = compare_final_scores([1.0, 1.0, 1.0], [1.0, 2.0, 3.0], "welch")
    # pooled variance (0 + 2·1) / 4 = 0.5, d = (1 − 2) / sqrt(0.5).
    assert result["effect_size"] == pytest.approx(-math.sqrt(2), rel=1e-12)
    assert result["p_value"] is not None and 0.0 < result["p_value"] < 1.0


def test_mann_whitney_matches_scipy() -> None:
    a, b = [1.0, 5.0, 2.5, 8.0], [3.0, 4.0, 6.0, 7.0, 0.5]
    result = compare_final_scores(a, b, "mannwhitney")
    expected = stats.mannwhitneyu(a, b, alternative="two-sided")
    assert result["statistic"] == float(expected.statistic)
    assert result["p_value"] == float(expected.pvalue)
    assert result["effect_size_name"] == "rank_biserial"


def test_rank_biserial_is_plus_one_when_a_is_fully_above_b() -> None:
    result = compare_final_scores([10.0, 11.0, 12.0], [1.0, 2.0, 3.0, 4.0], "mannwhitney")
    assert result["effect_size"] == 1.0


def test_rank_biserial_is_minus_one_when_a_is_fully_below_b() -> None:
    result = compare_final_scores([1.0, 2.0, 3.0, 4.0], [10.0, 11.0, 12.0], "mannwhitney")
    assert result["effect_size"] == -1.0


def test_rank_biserial_counts_pairs_where_a_wins() -> None:
    # a wins 3 of the 4 pairs (3>1, 5>1, 5>4): 2·3/4 − 1 = 0.5.
    result = compare_final_scores([3.0, 5.0], [1.0, 4.0], "mannwhitney")
    assert result["effect_size"] == 0.5


@pytest.mark.parametrize("test", ["welch", "mannwhitney"])
def test_identical_constant_groups_give_p_one_and_no_effect(test: str) -> None:
    # [0.1]·3 has variance ~1e-34 in floats; scipy's Welch then says p ≈ 0.29.
    result = compare_final_scores([0.1] * 3, [0.1] * 4, test)  # type: ignore[arg-type]
    assert result["p_value"] == 1.0
    assert result["effect_size"] == 0.0
    # Welch's t of no difference is 0; Mann-Whitney's U is n_a·n_b/2 (0 would mean a < b).
    assert result["statistic"] == (0.0 if test == "welch" else 6.0)
    assert result["mean_a"] == result["mean_b"] == 0.1
    assert_plain_json(result)


def test_welch_zero_variance_different_means_gives_none_not_inf() -> None:
    result = compare_final_scores([1.0, 1.0, 1.0], [2.0, 2.0], "welch")
    assert result["statistic"] is None
    assert result["p_value"] is None
    assert result["effect_size"] is None
    assert result["note"]
    assert (result["mean_a"], result["mean_b"]) == (1.0, 2.0)
    assert_plain_json(result)


def test_mann_whitney_zero_variance_different_means_is_defined() -> None:
    result = compare_final_scores([1.0, 1.0, 1.0], [2.0, 2.0], "mannwhitney")
    assert result["effect_size"] == -1.0
    assert result["p_value"] is not None
    assert_plain_json(result)


@pytest.mark.parametrize(("a", "b", "named"), [([1.0], [1.0, 2.0], "'a'"), ([1, 2], [], "'b'")])
def test_fewer_than_two_runs_raises_naming_the_group(
    a: list[float], b: list[float], named: str
) -> None:
    with pytest.raises(ComparisonError, match=named):
        compare_final_scores(a, b)


def test_compare_names_the_group_by_its_given_name() -> None:
    with pytest.raises(ComparisonError, match="'hne'"):
        compare_final_scores([1.0, 2.0], [3.0], names=("dne", "hne"))


def test_unknown_test_raises() -> None:
    with pytest.raises(ComparisonError, match="unknown test"):
        compare_final_scores([1, 2], [3, 4], "ks")  # type: ignore[arg-type]


# --- final_score_table ---------------------------------------------------------------------


def test_table_summarises_groups_and_tests_every_sorted_pair() -> None:
    finals = {"c": [5.0, 7.0, 9.0], "a": [1.0, 2.0, 3.0], "b": [2.0, 2.0, 5.0, 7.0]}
    table = final_score_table(finals, test="welch")
    assert list(table["groups"]) == ["a", "b", "c"]
    assert table["groups"]["c"]["n"] == 3
    assert table["groups"]["c"]["mean"] == 7.0
    assert table["groups"]["c"]["std"] == 2.0
    for group in table["groups"].values():
        assert group["ci_low"] <= group["mean"] <= group["ci_high"]
    assert [(pair["a"], pair["b"]) for pair in table["pairs"]] == [
        ("a", "b"),
        ("a", "c"),
        ("b", "c"),
    ]
    first = {key: value for key, value in table["pairs"][0].items() if key not in ("a", "b")}
    assert first == compare_final_scores(finals["a"], finals["b"], "welch")


def test_table_output_is_strict_json_even_for_degenerate_groups() -> None:
    finals = {"flat": [1.0, 1.0], "other_flat": [2.0, 2.0], "same": [1.0, 1.0], "x": [0, 3]}
    for test in ("welch", "mannwhitney"):
        assert_plain_json(final_score_table(finals, test=test))  # type: ignore[arg-type]


def test_a_one_run_group_is_summarised_but_tested_against_nothing() -> None:
    table = final_score_table({"hne": [1.0, 2.0], "dne": [3.0], "rs": [0.0, 0.5]})
    assert table["groups"]["dne"] == {"n": 1, "mean": 3.0, "std": None, "ci_low": None,
                                      "ci_high": None}
    assert [(p["a"], p["b"]) for p in table["pairs"]] == [("hne", "rs")]
    assert "'dne' (1 run)" in table["note"]
    assert_plain_json(table)
    with pytest.raises(ComparisonError, match="'empty'"):
        final_score_table({"empty": [], "hne": [1.0, 2.0]})

