"""backend.comparison and backend.curves: curves on a common frame grid, t-interval bands,
final-score tests with Holm-adjusted p-values, equivalence (TOST) and power.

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
    ComparisonError,
    adjust_tables,
    compare_final_scores,
    final_score_table,
    holm,
    t_interval,
    verdict,
)
from backend.curves import DEFAULT_GRID_POINTS, frames_grid, group_curves, resample
from backend.power import detectable_d, equivalence_power, equivalence_seeds, seeds_needed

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


# --- t_interval ----------------------------------------------------------------------------


def coverage(draw, n: int, interval, groups: int = 2000) -> float:
    """How often ``interval`` of ``groups`` simulated groups of ``n`` (seeded) covers the true
    mean 0 of ``draw``'s distribution."""
    samples = draw(np.random.default_rng(n), (n, groups))
    low, high = interval(samples)
    return float(np.mean((low <= 0.0) & (high >= 0.0)))


def percentile_bootstrap(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The interval the compare page drew before: a percentile bootstrap of the mean."""
    result = stats.bootstrap((samples,), np.mean, axis=0, method="percentile",
                             n_resamples=2000, rng=np.random.default_rng(0))
    return result.confidence_interval.low, result.confidence_interval.high


@pytest.mark.parametrize("n", [3, 5, 10])
def test_t_interval_covers_the_true_mean_95_percent_of_the_time_at_small_n(n: int) -> None:
    normal = lambda rng, shape: rng.normal(size=shape)  # noqa: E731
    assert 0.93 <= coverage(normal, n, t_interval) <= 0.97


def test_coverage_check_fails_the_percentile_bootstrap_the_page_used_to_draw() -> None:
    normal = lambda rng, shape: rng.normal(size=shape)  # noqa: E731
    assert coverage(normal, 3, percentile_bootstrap) < 0.93


def test_t_interval_is_mean_plus_minus_t_quantile_times_standard_error() -> None:
    samples = np.array([1.0, 2.0, 4.0])
    low, high = t_interval(samples)
    half = stats.t.ppf(0.975, 2) * samples.std(ddof=1) / math.sqrt(3)
    assert (float(low), float(high)) == pytest.approx((7 / 3 - half, 7 / 3 + half), rel=1e-12)
    scipy_ci = stats.ttest_1samp(samples, 0.0).confidence_interval(0.95)
    assert (float(low), float(high)) == pytest.approx((scipy_ci.low, scipy_ci.high), rel=1e-12)


def test_t_interval_of_two_points_is_twelve_times_wider_than_their_spread() -> None:
    # t(1) at 97.5% is 12.706: the honest width of a 2-seed interval, not [0, 1].
    low, high = t_interval(np.array([0.0, 1.0]))
    assert float(high - low) == pytest.approx(2 * 12.7062 * math.sqrt(0.5) / math.sqrt(2), rel=1e-4)


def test_t_interval_of_constant_samples_is_exactly_the_constant() -> None:
    low, high = t_interval(np.full(7, 0.1))
    assert float(low) == 0.1 and float(high) == 0.1


def test_t_interval_axis_selects_the_sample_dimension() -> None:
    samples = np.random.default_rng(4).normal(size=(6, 3))
    along_rows, along_columns = t_interval(samples, axis=0), t_interval(samples.T, axis=1)
    assert np.allclose(along_rows[0], along_columns[0])
    assert np.allclose(along_rows[1], along_columns[1])


def test_t_interval_needs_two_samples() -> None:
    with pytest.raises(ComparisonError, match="at least 2"):
        t_interval(np.array([3.0]))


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
    assert result["groups"]["y"]["ci_low"] is None  # one run: no interval
    assert result["ci_method"] == "t"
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


def test_tables_of_several_environments_are_adjusted_as_one_family() -> None:
    """Alone, each table's one pair is significant (adjusted p = raw p < 0.05) and equivalent
    within a wide margin; as one family of two, Holm doubles the smaller p-values, and the
    verdicts follow the family's adjusted values."""
    a = final_score_table({"ga": [10.0, 11.0, 12.0, 13.0], "rs": [7.0, 8.0, 9.0, 10.5]},
                          margin=20.0)
    b = final_score_table({"ga": [5.0, 6.0, 7.0, 8.0], "rs": [2.6, 3.4, 4.4, 5.6]},
                          margin=20.0)
    raw = [a["pairs"][0]["p_value"], b["pairs"][0]["p_value"]]
    tost = [a["pairs"][0]["equivalence"]["p_value"], b["pairs"][0]["equivalence"]["p_value"]]
    assert all(0.025 < p < 0.05 for p in raw), raw
    assert [t["pairs"][0]["verdict"] for t in (a, b)] == ["both", "both"]
    assert [t["adjusted_over"] for t in (a, b)] == [1, 1]
    adjust_tables([a, b])
    assert [t["pairs"][0]["p_adjusted"] for t in (a, b)] == holm(raw)
    assert [t["pairs"][0]["equivalence"]["p_adjusted"] for t in (a, b)] == holm(tost)
    assert all(t["pairs"][0]["p_adjusted"] > 0.05 for t in (a, b))
    assert [t["pairs"][0]["verdict"] for t in (a, b)] == ["equivalent", "equivalent"]
    assert [t["adjusted_over"] for t in (a, b)] == [2, 2]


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
    first = {key: value for key, value in table["pairs"][0].items()
             if key not in ("a", "b", "p_adjusted", "verdict")}
    assert first == compare_final_scores(finals["a"], finals["b"], "welch")
    low, high = t_interval(np.asarray(finals["c"]))
    assert (table["groups"]["c"]["ci_low"], table["groups"]["c"]["ci_high"]) == (low, high)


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



# --- multiplicity, equivalence, power ------------------------------------------------------


def test_holm_multiplies_the_smallest_p_by_the_family_size_and_keeps_order() -> None:
    # Sorted 0.01, 0.03, 0.04: 3·0.01, max(0.03, 2·0.03), max(0.06, 1·0.04).
    assert holm([0.04, 0.01, 0.03]) == pytest.approx([0.06, 0.03, 0.06])


def test_holm_leaves_undefined_p_values_out_of_the_family() -> None:
    assert holm([0.01, None, 0.04]) == pytest.approx([0.02, None, 0.04])
    assert holm([None]) == [None]


def test_table_adjusts_every_pair_over_the_pairs_shown() -> None:
    finals = {"a": [1.0, 2.0, 3.0], "b": [2.0, 3.5, 5.0], "c": [9.0, 10.0, 12.0]}
    table = final_score_table(finals)
    raw = [p["p_value"] for p in table["pairs"]]
    assert [p["p_adjusted"] for p in table["pairs"]] == pytest.approx(holm(raw))
    assert table["adjustment"] == "holm" and table["ci_method"] == "t"
    # a vs c differs even after the adjustment; a vs b is not shown to differ.
    assert [p["verdict"] for p in table["pairs"]] == ["inconclusive", "a<b", "a<b"]


def test_a_raw_p_below_alpha_is_not_significant_when_holm_lifts_it() -> None:
    # Three pairs with raw p ~0.02-0.04: each alone "significant", none after Holm.
    finals = {"a": [0.0, 1.0, 2.0, 3.0], "b": [2.6, 3.6, 4.6, 5.6], "c": [-2.6, -1.6, -0.6, 0.4]}
    table = final_score_table(finals)
    ab = table["pairs"][0]
    assert ab["p_value"] < 0.05 <= ab["p_adjusted"]
    assert ab["verdict"] == "inconclusive"


def test_welch_interval_of_the_difference_matches_scipy() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [2.0, 4.0, 7.0]
    result = compare_final_scores(a, b)
    expected = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert (result["diff_ci_low"], result["diff_ci_high"]) == (expected.low, expected.high)
    assert result["difference"] == 3.0 - 13 / 3


def test_tost_matches_statsmodels_and_claims_equivalence_only_within_the_margin() -> None:
    from statsmodels.stats.weightstats import ttost_ind

    rng = np.random.default_rng(5)
    a, b = rng.normal(100, 5, 12), rng.normal(101, 5, 12)
    wide = compare_final_scores(list(a), list(b), margin=10.0)
    assert wide["equivalence"]["p_value"] == ttost_ind(a, b, -10, 10, usevar="unequal")[0]
    table = final_score_table({"a": list(a), "b": list(b)}, margin=10.0)
    assert table["pairs"][0]["verdict"] == "equivalent"
    narrow = final_score_table({"a": list(a), "b": list(b)}, margin=0.5)
    assert narrow["pairs"][0]["verdict"] == "inconclusive"


def test_a_small_real_difference_inside_the_margin_is_both() -> None:
    a = [10.0, 10.1, 9.9, 10.05, 9.95, 10.0]
    b = [11.0, 11.1, 10.9, 11.05, 10.95, 11.0]
    assert final_score_table({"a": a, "b": b}, margin=3.0)["pairs"][0]["verdict"] == "both"


def test_equivalence_is_undefined_for_groups_without_spread() -> None:
    same = compare_final_scores([160.0, 160.0], [160.0, 160.0], margin=5.0)
    differ = compare_final_scores([160.0, 160.0], [150.0, 150.0], margin=50.0)
    assert same["equivalence"]["p_value"] is None
    assert differ["equivalence"] is None and differ["diff_ci_low"] is None
    pair = {**same, "p_adjusted": 1.0, "equivalence": {**same["equivalence"], "p_adjusted": None}}
    assert verdict(pair) == "inconclusive"


def test_margin_must_be_positive() -> None:
    with pytest.raises(ComparisonError, match="margin"):
        final_score_table({"a": [1.0, 2.0], "b": [1.0, 3.0]}, margin=0.0)


def test_detectable_effect_at_three_seeds_is_over_two_standard_deviations() -> None:
    from statsmodels.stats.power import TTestIndPower

    d = detectable_d(3, 3)
    assert d == TTestIndPower().solve_power(nobs1=3, ratio=1.0, alpha=0.05, power=0.8)
    assert 3.0 < d < 3.2  # a design of 3 seeds sees only differences of about 3 SDs
    result = compare_final_scores([1.0, 2.0, 3.0], [2.0, 3.0, 4.0])
    assert result["detectable_effect"] == pytest.approx(d * 1.0)  # pooled SD is 1


def test_seeds_needed_grows_with_the_square_of_the_noise_to_effect_ratio() -> None:
    assert seeds_needed(1.0, 1.0) == 17  # the textbook 16.7 per group at d = 1
    assert seeds_needed(0.5, 1.0) == 64
    assert seeds_needed(1.0, 0.0) is None
    pair = compare_final_scores([1.0, 2.0, 3.0], [2.0, 3.0, 4.0], plan_effect=1.0)
    assert pair["seeds_to_detect"] == 17


def test_the_planner_answers_at_both_extremes_without_failing() -> None:
    assert seeds_needed(1e3, 1.0) == 2  # the fewest a test needs already see it
    assert seeds_needed(1e-12, 1.0) is None  # beyond any number of seeds worth planning
    assert seeds_needed(1.0, 1e300) is None


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
def test_scores_that_overflow_give_nulls_not_invalid_json() -> None:
    table = final_score_table({"a": [1e308, -1e308, 3.0], "b": [1e308, 1e307]}, margin=1e12,
                              plan_effect=1e12)
    assert_plain_json(table)
    assert table["groups"]["a"]["std"] is None


@pytest.mark.parametrize(("n", "sd", "margin"),
                         [(25, 37.0, 27.2), (10, 1.0, 1.2), (30, 50.0, 40.0)])
def test_equivalence_power_agrees_with_a_seeded_simulation_of_welchs_tost(n, sd, margin) -> None:
    """The approximation the preregistered study was sized with, against 4,000 simulated
    designs of its own test (statsmodels' ttost_ind, Welch) with no true difference."""
    from statsmodels.stats.weightstats import ttost_ind

    rng = np.random.default_rng(7)
    passed = sum(ttost_ind(rng.normal(0, sd, n), rng.normal(0, sd, n), -margin, margin,
                           usevar="unequal")[0] < 0.05 for _ in range(4000))
    assert abs(equivalence_power(n, sd, margin) - passed / 4000) < 0.03


def test_equivalence_seeds_is_the_fewest_that_reach_the_power_and_none_past_the_cap() -> None:
    n = equivalence_seeds(37.0, 27.2)
    assert equivalence_power(n, 37.0, 27.2) >= 0.8 > equivalence_power(n - 1, 37.0, 27.2)
    assert equivalence_seeds(86.0, 27.2, cap=25) is None
    assert equivalence_power(25, 86.0, 27.2) == 0.0  # the interval is wider than the margin
    assert equivalence_power(25, 37.0, 10.0, difference=12.0) == 0.0  # outside: never passed
