"""Comparing groups of evolution runs: learning curves with bootstrap bands, and final scores
with a significance test and an effect size. The REST endpoint ``compare`` serves these.

Pure numpy + scipy, no web or database imports, so the statistics are tested on their own and
the endpoint only fetches runs and shapes the request. Every dict returned here is ready for
``json.dumps(..., allow_nan=False)``: plain ``int``/``float``/``list``/``None``, never a numpy
scalar, NaN or infinity; a value that is mathematically undefined is ``None``.

A run's learning curve is its elite's validation mean per generation, indexed by the training
frames used so far (frames strictly increasing). Runs are compared at equal frames, not equal
generations, because frames are the budget: generations of different population sizes or
episode lengths cost different amounts of simulation.

Longer than most modules: each statistic carries its derivation and references in its
docstring, and splitting curves from tests would split one comparison a reader checks whole.
"""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any, Literal

import numpy as np

Curve = tuple[np.ndarray, np.ndarray]
"""One run's learning curve: (frames, scores), equal lengths, frames strictly increasing."""

Test = Literal["welch", "mannwhitney"]

DEFAULT_GRID_POINTS = 200
"""Grid points for curves: smooth enough to plot, small enough to send for many groups."""

DEFAULT_CI_LEVEL = 0.95
DEFAULT_RESAMPLES = 2000
"""Bootstrap resamples: the usual count for percentile CIs, whose tails need more draws than
a standard error does; cheap here since resampling is one matrix product."""

DEFAULT_SEED = 0
"""Bootstrap seed: fixed so the same runs always give the same bands (cacheable, testable)."""

DEFAULT_TEST: Test = "welch"
MIN_RUNS_FOR_TEST = 2
"""A test or a standard deviation needs at least two runs per group."""

TESTS: tuple[Test, ...] = ("welch", "mannwhitney")


class ComparisonError(ValueError):
    """The runs cannot be compared as asked (too few runs, no common frame range, bad curve).

    The API turns it into a 4xx response: it is always a problem with the request's choice of
    runs or parameters, never a server fault.
    """


# --- learning curves -----------------------------------------------------------------------


def _checked_curve(frames: np.ndarray, scores: np.ndarray) -> Curve:
    """The curve as 1-D float arrays, or ComparisonError saying what is wrong with it."""
    frames = np.asarray(frames, dtype=np.float64)
    scores = np.asarray(scores, dtype=np.float64)
    if frames.ndim != 1 or scores.ndim != 1 or frames.shape != scores.shape:
        raise ComparisonError("a curve needs 1-D frames and scores of equal length")
    if frames.size == 0:
        raise ComparisonError("a curve needs at least one point")
    if not (np.all(np.isfinite(frames)) and np.all(np.isfinite(scores))):
        raise ComparisonError("a curve's frames and scores must be finite")
    if np.any(np.diff(frames) <= 0):
        raise ComparisonError("a curve's frames must be strictly increasing")
    return frames, scores


def frames_grid(curves: list[Curve], points: int = DEFAULT_GRID_POINTS) -> np.ndarray:
    """A common grid of frame counts, linearly spaced over the range every run covers.

    The range runs from the largest first frame to the smallest last frame: outside it some run
    has no elite yet (before its first generation) or has stopped (after its last), and a mean
    over the runs that remain would silently change which runs it averages.

    Values are rounded to whole frames (int64). When the range holds fewer than ``points``
    whole frame counts, the duplicates that rounding makes are dropped, so the grid is always
    strictly increasing and may be shorter than ``points`` (a single value when all runs meet
    at one frame count).

    Raises ComparisonError when there are no curves, ``points`` < 1, or the runs share no
    common range.
    """
    if points < 1:
        raise ComparisonError(f"points must be at least 1, not {points}")
    if not curves:
        raise ComparisonError("no runs to compare")
    checked = [_checked_curve(frames, scores) for frames, scores in curves]
    start = max(frames[0] for frames, _ in checked)
    stop = min(frames[-1] for frames, _ in checked)
    if start > stop:
        raise ComparisonError(
            f"the runs share no common frame range: one starts at {start:.0f} frames, "
            f"after another ends at {stop:.0f}"
        )
    grid = np.rint(np.linspace(start, stop, points)).astype(np.int64)
    return np.unique(grid)


def resample(frames: np.ndarray, scores: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The curve's score at each grid value: that of its last point at or before it.

    A step function, because that is what an evolution run's curve against frames means: at
    that many frames the known elite is the one from the last finished generation, and its
    score stands until the next generation replaces it. Interpolating would invent elites
    between generations; a running maximum would hide that a later elite can validate worse.

    Grid values past the last point keep the last score. Raises ComparisonError for a grid
    value before the first point (no elite is known there).
    """
    frames, scores = _checked_curve(frames, scores)
    grid = np.asarray(grid)
    if grid.size and np.min(grid) < frames[0]:
        raise ComparisonError(
            f"grid starts at {np.min(grid)} frames, before the curve's first point "
            f"at {frames[0]:.0f}"
        )
    index = np.searchsorted(frames, grid, side="right") - 1
    return scores[index]


def bootstrap_ci(
    samples: np.ndarray,
    axis: int = 0,
    level: float = DEFAULT_CI_LEVEL,
    resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_SEED,
) -> tuple[np.ndarray, np.ndarray]:
    """Percentile bootstrap confidence interval of the mean along ``axis``: (low, high).

    The bootstrap rather than a t-interval because run scores are often skewed or bimodal (a
    few runs escape a local optimum) and groups are small. All resample indices are drawn at
    once from ``np.random.default_rng(seed)``, so the result is deterministic for a seed, and
    every other position (e.g. each grid point of a curve) uses the same resampled runs, which
    keeps a band's shape coherent. The indices are turned into per-run counts, so memory grows
    with resamples × (runs + positions), not their product.

    The ends are clipped to the data's range, where the bootstrap mean always lies, which only
    removes rounding: a single sample, or constant samples, give low == high == that value.
    """
    data = np.moveaxis(np.asarray(samples, dtype=np.float64), axis, 0)
    n = data.shape[0]
    if n == 0:
        raise ComparisonError("bootstrap needs at least one sample")
    if not 0.0 < level < 1.0:
        raise ComparisonError(f"level must lie strictly between 0 and 1, not {level}")
    if resamples < 1:
        raise ComparisonError(f"resamples must be at least 1, not {resamples}")
    if not np.all(np.isfinite(data)):
        raise ComparisonError("bootstrap samples must be finite")
    rest = data.shape[1:]
    flat = data.reshape(n, -1)

    rng = np.random.default_rng(seed)
    indices = rng.integers(0, n, size=(resamples, n))
    rows = np.arange(resamples)[:, None] * n
    counts = np.bincount((rows + indices).ravel(), minlength=resamples * n)
    means = counts.reshape(resamples, n).astype(np.float64) @ flat / n

    tail = (1.0 - level) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail], axis=0)
    data_min, data_max = flat.min(axis=0), flat.max(axis=0)
    low = np.clip(low, data_min, data_max).reshape(rest)
    high = np.clip(high, data_min, data_max).reshape(rest)
    return low, high


def group_curves(
    runs_by_group: dict[str, list[Curve]],
    points: int = DEFAULT_GRID_POINTS,
    seed: int = DEFAULT_SEED,
) -> dict[str, Any]:
    """Mean learning curve and bootstrap band per group, all on one frame grid.

    One grid for all groups (the range every run of every group covers), so the curves can be
    drawn and read against each other. Each group's band uses the same seed, so a group's band
    does not change when another group is added to or removed from the comparison.

    Returns ``{"frames": [int], "ci_level": float, "groups": {name: {"runs": int,
    "mean": [float], "ci_low": [float], "ci_high": [float]}}}``, groups in sorted name order.
    Raises ComparisonError for an empty group (naming it) or when the runs share no range.
    """
    for name, runs in runs_by_group.items():
        if not runs:
            raise ComparisonError(f"group {name!r} has no runs")
    grid = frames_grid([run for runs in runs_by_group.values() for run in runs], points)
    groups: dict[str, dict[str, Any]] = {}
    for name in sorted(runs_by_group):
        runs = runs_by_group[name]
        table = np.stack([resample(frames, scores, grid) for frames, scores in runs])
        low, high = bootstrap_ci(table, axis=0, seed=seed)
        groups[name] = {
            "runs": len(runs),
            "mean": table.mean(axis=0).tolist(),
            "ci_low": low.tolist(),
            "ci_high": high.tolist(),
        }
    return {"frames": grid.tolist(), "ci_level": DEFAULT_CI_LEVEL, "groups": groups}


# --- final scores --------------------------------------------------------------------------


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
    """Exactly constant. Tested on the values, not on the variance, because the variance of
    equal floats such as [0.1, 0.1, 0.1] rounds to ~1e-34, not 0, and scipy then reports a
    meaningless finite t statistic."""
    return bool(values.min() == values.max())


def _mean(values: np.ndarray) -> float:
    """The mean, exact for constant groups (summing equal floats can be off by an ulp)."""
    return float(values[0]) if _is_constant(values) else float(values.mean())


def _std(values: np.ndarray) -> float:
    """Sample standard deviation (ddof=1), exactly 0 for constant groups."""
    return 0.0 if _is_constant(values) else float(values.std(ddof=1))


def _finite_or_none(value: float) -> float | None:
    """A plain float, or None where the value is undefined (NaN) or infinite: JSON has
    neither, and a client should see "undefined", not a number it might plot."""
    value = float(value)
    return value if math.isfinite(value) else None


def compare_final_scores(
    a: list[float],
    b: list[float],
    test: Test = DEFAULT_TEST,
    *,
    names: tuple[str, str] = ("a", "b"),
) -> dict[str, Any]:
    """Two-sided test of whether groups ``a`` and ``b`` differ in final score, with effect size.

    ``welch``: Welch's t-test (scipy.stats.ttest_ind, equal_var=False), which does not assume
    the groups' variances are equal (different encodings vary very differently); effect size
    Cohen's d = (mean a − mean b) / pooled SD (ddof=1). ``mannwhitney``: Mann-Whitney U
    (scipy.stats.mannwhitneyu, two-sided), for skewed scores; effect size the rank-biserial
    correlation 2·U_a/(n_a·n_b) − 1, in [−1, 1]. Both effect sizes are positive when a > b.

    Degenerate data, where scipy would give NaN or ±inf:

    * both groups the same constant: no difference at all, so p_value 1.0 and effect_size 0.0;
      the statistic is Welch's t = 0, and Mann-Whitney's U = n_a·n_b/2 (every pair a tie, the
      U of no difference; 0 would say "a is always below b");
    * Welch, both groups constant but different: there is no within-group spread to measure
      the difference against, so t, its degrees of freedom and d are undefined (scipy says
      t = ±inf, p = 0). statistic, p_value and effect_size are then ``None`` and ``note`` says
      why; the means still show the difference. Mann-Whitney is defined there (ranks only).

    Returns ``{"test", "statistic", "p_value", "effect_size", "effect_size_name", "mean_a",
    "mean_b", "n_a", "n_b", "note"}``; ``note`` is None unless a degenerate case applied.
    Raises ComparisonError naming the group (``names``) that has fewer than 2 runs, or for an
    unknown test.
    """
    if test not in TESTS:
        raise ComparisonError(f"unknown test {test!r}; expected one of {', '.join(TESTS)}")
    x = _checked_scores(a, names[0])
    y = _checked_scores(b, names[1])
    mean_x, mean_y = _mean(x), _mean(y)
    effect_name = "cohens_d" if test == "welch" else "rank_biserial"
    result: dict[str, Any] = {
        "test": test,
        "statistic": None,
        "p_value": None,
        "effect_size": None,
        "effect_size_name": effect_name,
        "mean_a": mean_x,
        "mean_b": mean_y,
        "n_a": int(x.size),
        "n_b": int(y.size),
        "note": None,
    }
    both_constant = _is_constant(x) and _is_constant(y)
    if both_constant and mean_x == mean_y:
        statistic = 0.0 if test == "welch" else x.size * y.size / 2.0
        result.update(statistic=statistic, p_value=1.0, effect_size=0.0)
        result["note"] = "both groups are the same constant: no difference"
        return result

    # scipy when a test runs, not on import: the request schemas name these tests, and every
    # process that loads them (each queue worker) would otherwise pay half a second for scipy.
    from scipy import stats

    if test == "welch":
        if both_constant:
            result["note"] = (
                "both groups are constant with different means: the t statistic, p-value "
                "and Cohen's d are undefined (zero variance)"
            )
            return result
        with warnings.catch_warnings():
            # A constant group's variance rounds to ~1e-34 and scipy warns; the other group's
            # variance dominates the Welch denominator, so the result is sound.
            warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
            outcome = stats.ttest_ind(x, y, equal_var=False)
        n_x, n_y = x.size, y.size
        pooled_var = ((n_x - 1) * _std(x) ** 2 + (n_y - 1) * _std(y) ** 2) / (n_x + n_y - 2)
        effect = (mean_x - mean_y) / math.sqrt(pooled_var)
    else:
        outcome = stats.mannwhitneyu(x, y, alternative="two-sided")
        effect = 2.0 * float(outcome.statistic) / (x.size * y.size) - 1.0

    result.update(
        statistic=_finite_or_none(outcome.statistic),
        p_value=_finite_or_none(outcome.pvalue),
        effect_size=_finite_or_none(effect),
    )
    return result


def final_score_table(
    finals_by_group: dict[str, list[float]],
    test: Test = DEFAULT_TEST,
    seed: int = DEFAULT_SEED,
) -> dict[str, Any]:
    """Per-group summary of final scores and a test for every pair of groups.

    Per group: n, mean, sample std (ddof=1) and a 95% percentile bootstrap CI of the mean;
    a group of one run has its score as the mean, and no std or CI (None). Pairs: every pair
    of groups with at least two runs each, in sorted name order (``a`` before ``b``), each with
    the ``compare_final_scores`` result; a pair with a one-run group is not tested, and
    ``note`` says so. The p-values are not corrected for multiple comparisons: with many
    groups, read them with that in mind (or apply Holm/Bonferroni client-side).

    Returns ``{"test": str, "ci_level": float, "groups": {name: {"n", "mean", "std",
    "ci_low", "ci_high"}}, "pairs": [{"a": name, "b": name, **compare_final_scores(...)}],
    "note": str | None}``. Raises ComparisonError when there are no groups, a group is empty,
    or a score is not finite.
    """
    if not finals_by_group:
        raise ComparisonError("no groups to compare")
    if test not in TESTS:
        raise ComparisonError(f"unknown test {test!r}; expected one of {', '.join(TESTS)}")
    names = sorted(finals_by_group)
    values = {name: _checked_scores(finals_by_group[name], name, least=1) for name in names}
    groups: dict[str, dict[str, Any]] = {}
    for name in names:
        single = values[name].size < MIN_RUNS_FOR_TEST
        low, high = ((None, None) if single else
                     bootstrap_ci(values[name], level=DEFAULT_CI_LEVEL, seed=seed))
        groups[name] = {
            "n": int(values[name].size),
            "mean": _mean(values[name]),
            "std": None if single else _std(values[name]),
            "ci_low": None if single else float(low),
            "ci_high": None if single else float(high),
        }
    alone = [name for name in names if values[name].size < MIN_RUNS_FOR_TEST]
    tested = [name for name in names if name not in alone]
    pairs = [
        {
            "a": first,
            "b": second,
            **compare_final_scores(
                finals_by_group[first], finals_by_group[second], test, names=(first, second)
            ),
        }
        for first, second in itertools.combinations(tested, 2)
    ]
    note = (f"not tested against the others, {MIN_RUNS_FOR_TEST} runs per group being the "
            f"least a test needs: {', '.join(f'{n!r} (1 run)' for n in alone)}"
            if alone else None)
    return {"test": test, "ci_level": DEFAULT_CI_LEVEL, "groups": groups, "pairs": pairs,
            "note": note}
