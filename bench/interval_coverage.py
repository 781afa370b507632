"""How often the compare page's 95% intervals of a group's mean cover the true mean, at the
lab's sample sizes: simulated groups of n = 2, 3, 5 and 10 from a normal and from a skewed
(lognormal, sigma 1) distribution, for the t-interval the page draws (backend/comparison.py)
and for the percentile bootstrap it drew before (#29). The normal case is pinned by
tests/backend/test_comparison.py; the skewed one is measured here and stated, not pinned.

Seeded (numpy's default_rng(n) per sample size), so a rerun prints the same table. The
bootstrap is scipy.stats.bootstrap's percentile method with 2,000 resamples, the page's old
count.

Usage: python bench/interval_coverage.py [--groups 4000]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy import stats

from backend.comparison import t_interval

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

SIZES = (2, 3, 5, 10)
DISTRIBUTIONS = {
    "normal": (lambda rng, shape: rng.normal(size=shape), 0.0),
    "lognormal (σ = 1)": (lambda rng, shape: rng.lognormal(0.0, 1.0, size=shape),
                          math.exp(0.5)),
}


def bootstrap(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    result = stats.bootstrap((samples,), np.mean, axis=0, method="percentile",
                             n_resamples=2000, rng=np.random.default_rng(0))
    return result.confidence_interval.low, result.confidence_interval.high


def coverage(draw, mean: float, n: int, interval, groups: int) -> float:
    samples = draw(np.random.default_rng(n), (n, groups))
    low, high = interval(samples)
    return float(np.mean((low <= mean) & (mean <= high)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--groups", type=int, default=4000)
    args = parser.parse_args()
    rows = [[name, n, f"{coverage(draw, mean, n, t_interval, args.groups):.1%}",
             f"{coverage(draw, mean, n, bootstrap, args.groups):.1%}"]
            for name, (draw, mean) in DISTRIBUTIONS.items() for n in SIZES]
    body = (f"{args.groups:,} simulated groups per row; the share whose 95% interval holds the "
            "distribution's true mean (a valid 95% interval: 95%, within about ±0.7% here).\n\n"
            + table(["distribution", "n", "t-interval (the page now)",
                     "percentile bootstrap (before)"], rows)
            + "\n\nOn normal scores the t-interval keeps its promise at every n; the bootstrap "
              "falls short most where the lab works (n = 2–5). On strongly skewed scores both "
              "cover less than 95% at small n, the t-interval less badly; a few runs that "
              "escape a local optimum make a study's scores look like this, and no interval "
              "of 3 seeds can fix that: more seeds can.")
    write_section("interval-coverage", "How often a 95% interval covers the mean", body,
                  doc=RESULTS, header=RESULTS_HEADER, machine=False)


if __name__ == "__main__":
    main()
