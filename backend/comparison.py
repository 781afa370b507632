"""Comparing groups of evolution runs' final scores (scored at equal frames, backend/scoring.py):
intervals valid at 2–10 seeds, Holm-corrected tests, equivalence and power. Their learning
curves are in backend/curves.py, drawn with this module's t-interval.

Why these statistics (DESIGN.md §4): at the lab's 3–10 seeds a percentile bootstrap of the mean
covers 74–92% instead of 95% (simulated in tests/backend/test_comparison.py); Student's t-interval
keeps its level at every n for normal scores, and Welch's interval and test do the same for a
difference of means with unequal variances. Every pair on a page is one family: its p-values are
Holm-adjusted (statsmodels ``multipletests``), and "significant" reads the adjusted value. "No
difference found" is not parity: parity is claimed only by an equivalence test (two one-sided
Welch tests, TOST, statsmodels ``ttost_ind``) against a margin the user states, and each pair
says the smallest effect its sample sizes could detect (backend/power.py). Lakens
(2017), "Equivalence tests", Soc. Psychol. Personal. Sci., is the reading for TOST and margins.

Pure numpy + scipy + statsmodels (imported when a statistic runs, not when the request schemas
load this module), no web or database imports. Every dict returned is ready for
``json.dumps(..., allow_nan=False)``; a value that is mathematically undefined is ``None``.
"""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any, Literal

import numpy as np

from backend.power import ALPHA, MIN_RUNS_FOR_TEST, POWER, detectable_d, seeds_needed

Test = Literal["welch", "mannwhitney"]
TESTS: tuple[Test, ...] = ("welch", "mannwhitney")
DEFAULT_TEST: Test = "welch"

DEFAULT_CI_LEVEL = 0.95

CI_METHOD = "t"  # how every interval of a mean here is drawn (a difference: Welch's)
CI_METHOD_TEXT = "Student's t-interval of the mean (n − 1 degrees of freedom)"
ADJUSTMENT = "holm"


class ComparisonError(ValueError):
    """The runs cannot be compared as asked (too few runs, no common frame range, bad curve):
    always the request's choice of runs or parameters, so the API answers it with a 4xx."""


def t_interval(samples: np.ndarray, axis: int = 0, level: float = DEFAULT_CI_LEVEL
               ) -> tuple[np.ndarray, np.ndarray]:
    """Student's t confidence interval of the mean along ``axis``: mean ± t(n−1) · s/√n.

    Exact for normal samples at every n ≥ 2, and the honest width at 2–5 seeds (at n = 2 the
    multiplier is 12.7, not the bootstrap's implicit ~1). Constant samples give low == high ==
    the constant exactly. Raises ComparisonError for fewer than two samples or a bad level.
    """
    from scipy import stats

    data = np.moveaxis(np.asarray(samples, dtype=np.float64), axis, 0)
    n = data.shape[0]
    if n < MIN_RUNS_FOR_TEST:
        raise ComparisonError(f"a t-interval needs at least {MIN_RUNS_FOR_TEST} samples")
    if not 0.0 < level < 1.0:
        raise ComparisonError(f"level must lie strictly between 0 and 1, not {level}")
    if not np.all(np.isfinite(data)):
        raise ComparisonError("samples must be finite")
    constant = data.min(axis=0) == data.max(axis=0)
    mean = np.where(constant, data[0], data.mean(axis=0))
    half = stats.t.ppf(0.5 + level / 2.0, n - 1) * data.std(axis=0, ddof=1) / math.sqrt(n)
    half = np.where(constant, 0.0, half)
    return mean - half, mean + half


def _checked_scores(scores: list[float], name: str, least: int = MIN_RUNS_FOR_TEST
                    ) -> np.ndarray:
    """The group's final scores as a float array, or ComparisonError naming the group."""
    values = np.asarray(scores, dtype=np.float64)
    if values.ndim != 1:
        raise ComparisonError(f"group {name!r}: final scores must be a flat list")
    if values.size < least:
        raise ComparisonError(
            f"group {name!r} has {values.size} run(s); at least {least} are needed"
        )
    if not np.all(np.isfinite(values)):
        raise ComparisonError(f"group {name!r}: final scores must be finite")
    return values


def _is_constant(values: np.ndarray) -> bool:
    """Exactly constant, tested on the values: the variance of [0.1, 0.1, 0.1] rounds to
    ~1e-34, not 0, and scipy would then report a meaningless finite statistic."""
    return bool(values.min() == values.max())


def _mean(values: np.ndarray) -> float:
    """The mean, exact for constant groups (summing equal floats can be off by an ulp)."""
    return float(values[0]) if _is_constant(values) else float(values.mean())


def _std(values: np.ndarray) -> float:
    """Sample standard deviation (ddof=1), exactly 0 for constant groups."""
    return 0.0 if _is_constant(values) else float(values.std(ddof=1))


def _finite_or_none(value: float | None) -> float | None:
    """A plain float, or None where the value is undefined or infinite (JSON has neither)."""
    return None if value is None or not math.isfinite(float(value)) else float(value)


def compare_final_scores(a: list[float], b: list[float], test: Test = DEFAULT_TEST, *,
                         names: tuple[str, str] = ("a", "b"), margin: float | None = None,
                         plan_effect: float | None = None) -> dict[str, Any]:
    """Two-sided test of whether groups ``a`` and ``b`` differ in final score, with the
    effect size, Welch's interval of the difference, the detectable effect and, given a
    ``margin`` (score points, > 0), the equivalence test within ±margin.

    ``welch``: Welch's t-test (scipy ttest_ind, equal_var=False), effect size Cohen's d with
    the pooled SD. ``mannwhitney``: Mann-Whitney U, effect size the rank-biserial correlation
    2·U_a/(n_a·n_b) − 1. Both are positive when a > b. The difference's interval and TOST are
    Welch's whichever test is chosen (a rank test has no interval in score points).

    Degenerate data: two identical constant groups differ by nothing (p 1, effect 0, interval
    [0, 0]); two different constant groups have no spread to measure the difference against,
    so Welch's statistic, p, d, interval and TOST are None and ``note`` says why (Mann-Whitney
    stays defined: ranks only). Raises ComparisonError for a group of fewer than 2 runs (named
    by ``names``) or an unknown test.
    """
    if test not in TESTS:
        raise ComparisonError(f"unknown test {test!r}; expected one of {', '.join(TESTS)}")
    x, y = _checked_scores(a, names[0]), _checked_scores(b, names[1])
    mean_x, mean_y = _mean(x), _mean(y)
    pooled_sd = math.sqrt(((x.size - 1) * _std(x) ** 2 + (y.size - 1) * _std(y) ** 2)
                          / (x.size + y.size - 2))
    d_min = detectable_d(int(x.size), int(y.size))
    result: dict[str, Any] = {
        "test": test, "statistic": None, "p_value": None, "effect_size": None,
        "effect_size_name": "cohens_d" if test == "welch" else "rank_biserial",
        "mean_a": mean_x, "mean_b": mean_y, "n_a": int(x.size), "n_b": int(y.size),
        "difference": mean_x - mean_y, "diff_ci_low": None, "diff_ci_high": None,
        "pooled_sd": pooled_sd, "detectable_d": d_min,
        "detectable_effect": d_min * pooled_sd if pooled_sd > 0 else None,
        "seeds_to_detect": None if plan_effect is None else seeds_needed(plan_effect,
                                                                         pooled_sd),
        "equivalence": None, "note": None,
    }
    both_constant = _is_constant(x) and _is_constant(y)
    if both_constant and mean_x == mean_y:
        result.update(statistic=0.0 if test == "welch" else x.size * y.size / 2.0,
                      p_value=1.0, effect_size=0.0, diff_ci_low=0.0, diff_ci_high=0.0,
                      note="both groups are the same constant: no difference")
        if margin is not None:  # no spread: TOST, like Welch, has nothing to measure against
            result["equivalence"] = {"margin": margin, "p_value": None}
        return result
    from scipy import stats

    if both_constant:
        result["note"] = ("both groups are constant with different means: Welch's statistic, "
                          "p-value, interval and equivalence test are undefined (no spread)")
    else:
        with warnings.catch_warnings():
            # A constant group's variance rounds to ~1e-34; the other group's variance
            # dominates Welch's denominator, so the result is sound.
            warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
            welch = stats.ttest_ind(x, y, equal_var=False)
            interval = welch.confidence_interval(DEFAULT_CI_LEVEL)
        result.update(diff_ci_low=_finite_or_none(interval.low),
                      diff_ci_high=_finite_or_none(interval.high))
        if margin is not None:
            from statsmodels.stats.weightstats import ttost_ind

            p_tost = ttost_ind(x, y, -margin, margin, usevar="unequal")[0]
            result["equivalence"] = {"margin": margin, "p_value": _finite_or_none(p_tost)}
        if test == "welch":
            result.update(statistic=_finite_or_none(welch.statistic),
                          p_value=_finite_or_none(welch.pvalue),
                          effect_size=_finite_or_none((mean_x - mean_y) / pooled_sd))
    if test == "mannwhitney":
        outcome = stats.mannwhitneyu(x, y, alternative="two-sided")
        result.update(statistic=_finite_or_none(outcome.statistic),
                      p_value=_finite_or_none(outcome.pvalue),
                      effect_size=2.0 * float(outcome.statistic) / (x.size * y.size) - 1.0)
    return result


def holm(p_values: list[float | None]) -> list[float | None]:
    """Holm's step-down adjustment over the defined p-values (statsmodels multipletests); an
    undefined p (None) stays None and is not counted in the family."""
    defined = [p for p in p_values if p is not None]
    if not defined:
        return list(p_values)
    from statsmodels.stats.multitest import multipletests

    adjusted = iter(multipletests(defined, alpha=ALPHA, method="holm")[1].tolist())
    return [None if p is None else float(next(adjusted)) for p in p_values]


def verdict(pair: dict[str, Any]) -> str:
    """What a pair's adjusted tests allow one to say: ``"a>b"``/``"a<b"`` (a difference
    significant after Holm), ``"equivalent"`` (TOST rejects a difference beyond the margin,
    after Holm), ``"both"`` (a real difference smaller than the margin), or ``"inconclusive"``
    (neither: no difference found, and none excluded either)."""
    different = pair["p_adjusted"] is not None and pair["p_adjusted"] < ALPHA
    equivalence = pair["equivalence"]
    equivalent = bool(equivalence and equivalence["p_adjusted"] is not None
                      and equivalence["p_adjusted"] < ALPHA)
    if different and equivalent:
        return "both"
    if different:
        return "a>b" if pair["mean_a"] > pair["mean_b"] else "a<b"
    return "equivalent" if equivalent else "inconclusive"


def group_summary(scores: list[float] | np.ndarray) -> dict[str, Any]:
    """One group's n, mean, sample std and t-interval of the mean (None for one run): what
    the compare table and a sweep's points show of a group."""
    v = _checked_scores(list(np.asarray(scores, dtype=np.float64)), "group", least=1)
    single = v.size < MIN_RUNS_FOR_TEST
    low, high = (None, None) if single else map(float, t_interval(v))
    return _finite({"n": int(v.size), "mean": _mean(v), "std": None if single else _std(v),
                    "ci_low": _finite_or_none(low), "ci_high": _finite_or_none(high)})


def final_score_table(finals_by_group: dict[str, list[float]], test: Test = DEFAULT_TEST, *,
                      margin: float | None = None, plan_effect: float | None = None
                      ) -> dict[str, Any]:
    """Per-group summary of final scores and the tests of every pair of groups, as one family.

    Per group: n, mean, sample std and the t-interval of the mean (None for one run). Pairs:
    every pair of groups with two runs or more each, in sorted order, with
    ``compare_final_scores``' result, its Holm-adjusted p-value (``p_adjusted``) and, given a
    margin, the Holm-adjusted TOST p-value, both over the pairs shown, and ``verdict``. A
    group of one run is named in ``note`` and tested against nothing.
    """
    if not finals_by_group:
        raise ComparisonError("no groups to compare")
    if test not in TESTS:
        raise ComparisonError(f"unknown test {test!r}; expected one of {', '.join(TESTS)}")
    if margin is not None and not (math.isfinite(margin) and margin > 0):
        raise ComparisonError(f"margin must be a positive number of score points, not {margin}")
    names = sorted(finals_by_group)
    values = {name: _checked_scores(finals_by_group[name], name, least=1) for name in names}
    groups = {name: group_summary(v) for name, v in values.items()}
    alone = [name for name in names if values[name].size < MIN_RUNS_FOR_TEST]
    tested = [name for name in names if name not in alone]
    pairs = [{"a": first, "b": second,
              **compare_final_scores(finals_by_group[first], finals_by_group[second], test,
                                     names=(first, second), margin=margin,
                                     plan_effect=plan_effect)}
             for first, second in itertools.combinations(tested, 2)]
    family = adjust(pairs)
    note = (f"not tested against the others, {MIN_RUNS_FOR_TEST} runs per group being the "
            f"least a test needs: {', '.join(f'{n!r} (1 run)' for n in alone)}"
            if alone else None)
    return _finite({"test": test, "ci_level": DEFAULT_CI_LEVEL, "ci_method": CI_METHOD,
                    "ci_method_text": CI_METHOD_TEXT, "adjustment": ADJUSTMENT, "alpha": ALPHA,
                    "power": POWER, "margin": margin, "plan_effect": plan_effect,
                    "groups": groups, "pairs": pairs, "adjusted_over": family, "note": note})


def adjust(pairs: list[dict[str, Any]]) -> int:
    """Holm-adjust ``pairs`` as one family, in place: each pair's ``p_adjusted``, its TOST's
    ``p_adjusted`` and its ``verdict``. Returns the family's size (the pairs with a p-value).
    The tables of several environments are adjusted together (``adjust_tables``)."""
    for pair, adjusted in zip(pairs, holm([p["p_value"] for p in pairs]), strict=True):
        pair["p_adjusted"] = adjusted
    tost = [p["equivalence"] for p in pairs if p["equivalence"] is not None]
    for equivalence, adjusted in zip(tost, holm([e["p_value"] for e in tost]), strict=True):
        equivalence["p_adjusted"] = adjusted
    for pair in pairs:
        pair["verdict"] = verdict(pair)
    return sum(p["p_value"] is not None for p in pairs)


def adjust_tables(tables: list[dict[str, Any]]) -> None:
    """Re-adjust the pairs of several ``final_score_table``s as one family, in place: p-values
    are corrected over every pair shown, not per table (a page of five games' tables at
    α = 0.05 each would find a difference somewhere far more often than 5% of the time)."""
    family = adjust([pair for table in tables for pair in table["pairs"]])
    for table in tables:
        table["adjusted_over"] = family


def _finite(value: Any) -> Any:
    """``value`` with every float that overflowed (scores near ±1e308 summed or squared) as
    None, so that the table is always valid JSON."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return _finite_or_none(value) if isinstance(value, float) else value
