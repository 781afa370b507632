"""Which episodes a run plays, by seed: training, validation, the final test, and a test of any
generation's elite that no selection has seen.

The algorithms ask for their episodes here (``training_rows``, ``validation_seeds``,
``final_test_seeds``), so what a run played and what a test of it must avoid cannot drift
apart. Every seed is ``seeding.env_seed`` of the run seed, a purpose and coordinates.

**Why a test of generation g is unbiased.** Generation g's elite is the best of C candidates
on its validation episodes, and the candidates the best of N on training episodes: its
validation mean is biased upwards (the winner's curse), by an amount that depends on the arm's
spread. A test is an estimate free of that choice only if none of its episodes took part in
it. Seeds are 31-bit hashes, so distinct coordinates can still give one seed (a run of 500
generations of 256 individuals draws 128,000 training seeds; about 4 of them collide with
another, and a test episode hits one of them with probability ~6e-5). ``elite_test_seeds``
therefore does not rely on distinct purposes alone: it draws ``(run seed, "elite-test", g, k)``
for k = 0, 1, ... and skips every draw that is a training or validation seed of generations
0..g (``selection_seeds``, the episodes that chose the elite) or repeats an earlier draw. The
seeds of later generations did not choose elite g and are not excluded.

Torch-free: the API derives a test's seeds when it schedules one.
"""

from __future__ import annotations

from collections.abc import Iterable

from . import seeding
from .config import RunConfig
from .registry import ALGORITHMS


def training_rows(config: RunConfig, generation: int) -> list[list[int]]:
    """The training episodes of one generation, a row per evaluated genome: N individuals of
    ``episodes_per_individual`` episodes each, or, for a mirrored algorithm (ES), one row per
    pair, which both members of the pair play."""
    c, g = config, generation
    if ALGORITHMS[c.algorithm].mirrored:
        return [[seeding.env_seed(c.seed, seeding.PURPOSE_ES_EPISODE, g, pair, e)
                 for e in range(c.episodes_per_individual)]
                for pair in range(c.population_size // 2)]
    return [[seeding.env_seed(c.seed, seeding.PURPOSE_TRAIN_EPISODE, g, i, e)
             for e in range(c.episodes_per_individual)]
            for i in range(c.population_size)]


def validation_seeds(config: RunConfig, generation: int) -> list[int]:
    """The E episodes every candidate for generation ``generation``'s elite is validated on."""
    return [seeding.env_seed(config.seed, seeding.PURPOSE_VALIDATION_EPISODE, generation, e)
            for e in range(config.validation_split[1])]


def final_test_seeds(config: RunConfig) -> list[int]:
    """The final elite's ``test_episodes`` episodes (the run's own test, after its last
    generation)."""
    return [seeding.env_seed(config.seed, seeding.PURPOSE_TEST_EPISODE, e)
            for e in range(config.test_episodes)]


def selection_seeds(config: RunConfig, generation: int) -> set[int]:
    """Every seed that took part in choosing generation ``generation``'s elite: the training
    and validation episodes of generations 0 to ``generation``."""
    chosen: set[int] = set()
    for g in range(generation + 1):
        for row in training_rows(config, g):
            chosen.update(row)
        chosen.update(validation_seeds(config, g))
    return chosen


def elite_test_seeds(config: RunConfig, generation: int, episodes: int,
                     exclude: Iterable[int] | None = None) -> list[int]:
    """``episodes`` distinct seeds for a test of generation ``generation``'s elite, none of
    them a seed that chose it (the module's docstring says why and how). ``exclude``: the
    seeds to avoid, when the caller has them already (default ``selection_seeds``)."""
    avoid = set(selection_seeds(config, generation) if exclude is None else exclude)
    seeds: list[int] = []
    k = 0
    while len(seeds) < episodes:
        seed = seeding.env_seed(config.seed, seeding.PURPOSE_ELITE_TEST, generation, k)
        k += 1
        if seed not in avoid:
            seeds.append(seed)
            avoid.add(seed)
    return seeds
