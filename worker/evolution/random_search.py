"""Random search (``'rs'``): N fresh genomes every generation, the paper's baseline.

Such et al. (2017) show that on some Atari games random search over the same seed-list genomes
rivals DQN, A3C and ES; the seed paper uses it as the floor any encoding must clear. Nothing
is inherited between generations except the elite, which competes again in each validation
(the best genome seen so far, not a parent). The phases are ``population.py``'s.
"""

from __future__ import annotations

from .genome import Genome
from .population import PopulationAlgorithm, PopulationState


class RandomSearch(PopulationAlgorithm):
    """Every generation is fresh; the previous elite is re-validated beside the candidates."""

    def next_population(self, state: PopulationState, elite: Genome
                        ) -> tuple[list[Genome], int]:
        g = state.generation + 1
        return [self.fresh(g, i) for i in range(self.config.population_size)], -1
