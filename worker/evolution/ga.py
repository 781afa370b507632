"""The Deep GA of Such et al. (2017), "Deep Neuroevolution: Genetic Algorithms Are a
Competitive Alternative for Training Deep Neural Networks for Reinforcement Learning"
(uber-research/deep-neuroevolution), as an ask/tell algorithm of the registry (``'ga'``).

Generation g+1 is the elite of g, unchanged, plus N-1 children, each of a parent drawn
uniformly from the top T by training fitness with one Gaussian mutation appended. Under the
hypernetwork encoding (HNE) a mutation touches either H or z (``hyper.z_mutation_prob``), each
with its own sigma when set; with ``hyper.mutation_scale = 'policy'`` each target's sigma is
the parent lineage's, measured in the policy's terms (``mutation_scale.py``). The phases
(evaluate, validate, test) are ``population.py``'s.
"""

from __future__ import annotations

from . import seeding
from .genome import Genome
from .mutation_scale import target_sigmas
from .population import PopulationAlgorithm, PopulationState
from .selection import mutation_seed, parent_rank, rank


class DeepGA(PopulationAlgorithm):
    """Truncation selection, one elite, mutation only."""

    def next_population(self, state: PopulationState, elite: Genome
                        ) -> tuple[list[Genome], int]:
        g, n = state.generation + 1, self.config.population_size
        assert state.fitness is not None
        order = rank(state.fitness)
        parents = [state.population[i] for i in order[: self.config.truncation]]
        return [elite, *(self._child(parents, g, i) for i in range(1, n))], 0

    def _child(self, parents: list[Genome], generation: int, index: int) -> Genome:
        seed = self.config.seed
        parent = parents[parent_rank(seed, len(parents), generation, index)]
        target = self._mutation_target(generation, index)
        return parent.mutate(mutation_seed(seed, generation, index),
                             self._mutation_sigma(parent, target), target)

    def _mutation_target(self, generation: int, index: int) -> str:
        if self.config.encoding != "hyper":
            return next(iter(self.encoding.targets))
        from .hyper import TARGET_H, TARGET_Z

        touches_z = seeding.bernoulli(self.config.seed, seeding.PURPOSE_HYPER_TARGET,
                                      self.config.hyper.z_mutation_prob, generation, index)
        return TARGET_Z if touches_z else TARGET_H

    def _mutation_sigma(self, parent: Genome, target: str) -> float:
        return target_sigmas(self.config, self.encoding, parent.init_seed)[target]
