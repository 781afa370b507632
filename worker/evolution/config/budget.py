"""How a generation's frames split between training and validation when C and E are unset:
the rule that ``RunConfig.validation_split`` applies (and ``resolved`` stores in a new run), so
that validating the elite costs about a quarter of a generation whatever N is."""

from __future__ import annotations

import math

# The unset C and E aim at validation frames of a third of the training frames, a quarter of
# a generation: Such et al.'s 10 candidates x 30 episodes against N = 1,000.
TRAINING_PER_VALIDATION = 3
AUTO_MAX_CANDIDATES = 10
AUTO_MIN_VALIDATION_EPISODES = 3  # the fewest that the elite's curve can call a mean
AUTO_MAX_VALIDATION_EPISODES = 30


def auto_validation(population: int, episodes_per_individual: int = 1,
                    candidates: int | None = None, length_ratio: float = 1.0
                    ) -> tuple[int, int]:
    """(C, E) for a population of N: C = round(sqrt(N) / 3) within [1, 10] (or as given);
    E = N k r / (3 (C + 1)) within [3, 30], where r is a training episode's length ÷ a
    validation episode's (episode_priors), so that the (C + 1) E validation episodes cost
    about a third of the N k training ones' frames: a quarter of the generation. With r = 1:
    N = 64 gives (3, 5), N = 256 (5, 14), N = 1,000 (10, 30), Such et al.'s values."""
    c = candidates or min(AUTO_MAX_CANDIDATES, population,
                          max(1, round(math.sqrt(population) / 3)))
    e = math.floor(population * episodes_per_individual * length_ratio
                   / (TRAINING_PER_VALIDATION * (c + 1)) + 1e-9)
    return c, min(AUTO_MAX_VALIDATION_EPISODES, max(AUTO_MIN_VALIDATION_EPISODES, e))
