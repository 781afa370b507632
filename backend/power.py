"""Planning seeds: the smallest effect a design detects, the seeds a difference needs, and the
power of an equivalence test (TOST) at a margin: what each pair on the compare page states, and
what a preregistered study is sized with (bench/preregister.py). Pure scipy and statsmodels,
imported when a statistic runs."""

from __future__ import annotations

import math
import warnings

ALPHA = 0.05
"""The family-wise error rate of a page's pairwise tests (Holm) and of its equivalence tests."""
POWER = 0.8
"""The power at which each pair's detectable effect and the seed planner are computed."""
MIN_RUNS_FOR_TEST = 2
"""A test, a standard deviation or a t-interval needs at least two runs per group."""


def detectable_d(n_a: int, n_b: int, alpha: float = ALPHA, power: float = POWER) -> float:
    """The smallest standardised difference (Cohen's d) that a two-sided two-sample t-test at
    ``alpha`` detects with ``power`` at these group sizes (statsmodels TTestIndPower: pooled
    degrees of freedom, a close approximation to Welch's for the lab's similar group sizes)."""
    from statsmodels.stats.power import TTestIndPower

    return float(TTestIndPower().solve_power(effect_size=None, nobs1=n_a, ratio=n_b / n_a,
                                             alpha=alpha, power=power))


def seeds_needed(effect: float, sd: float, alpha: float = ALPHA, power: float = POWER
                 ) -> int | None:
    """Seeds per group for a two-sided t-test at ``alpha`` to detect a difference of
    ``effect`` score points with ``power``, when runs vary by ``sd``; None when undefined
    (no spread measured yet, or a zero effect)."""
    if sd <= 0 or effect == 0 or not math.isfinite(effect / sd):
        return None
    from statsmodels.stats.power import TTestIndPower

    d, solver = abs(effect) / sd, TTestIndPower()
    if d > 100 or solver.power(d, MIN_RUNS_FOR_TEST, alpha, ratio=1.0) >= power:
        return MIN_RUNS_FOR_TEST  # so large an effect that the fewest runs a test needs see it
    if d < 1e-4:
        return None  # over a billion seeds per group: nothing to plan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the root finder's, where it does not converge
        n = solver.solve_power(effect_size=d, nobs1=None, ratio=1.0, alpha=alpha, power=power)
    return math.ceil(n) if math.isfinite(n) else None


def equivalence_power(n: int, sd: float, margin: float, difference: float = 0.0,
                      alpha: float = ALPHA) -> float:
    """The power of TOST within ±``margin`` with ``n`` runs per group varying by ``sd``, when
    the true difference is ``difference``: the shifted central-t approximation of Chow, Shao &
    Wang ("Sample Size Calculations in Clinical Research", §3.2), with 2n - 2 degrees of
    freedom, floored at 0 (a margin narrower than the interval can never be passed)."""
    from scipy import stats

    if n < MIN_RUNS_FOR_TEST or sd <= 0 or margin <= abs(difference):
        return 0.0
    df, se = 2 * n - 2, sd * math.sqrt(2.0 / n)
    critical = stats.t.ppf(1 - alpha, df)
    power = (stats.t.cdf((margin - difference) / se - critical, df)
             + stats.t.cdf((margin + difference) / se - critical, df) - 1)
    return max(0.0, float(power))


def equivalence_seeds(sd: float, margin: float, power: float = POWER, cap: int = 10_000,
                      alpha: float = ALPHA) -> int | None:
    """The fewest runs per group (at most ``cap``) whose TOST within ±``margin`` has
    ``power`` when the true difference is 0; None when even ``cap`` runs have not."""
    for n in range(MIN_RUNS_FOR_TEST, cap + 1):
        if equivalence_power(n, sd, margin, alpha=alpha) >= power:
            return n
    return None
