"""The Deep GA's choices as pure functions of the run's seed and coordinates: the ranking by
training fitness and each child's parent. The GA makes its children with them (``ga.py``) and
the lineage view retraces them (``lineage.py``), so the two can never disagree. Torch-free."""

from __future__ import annotations

from collections.abc import Sequence

from . import seeding


def rank(fitness: Sequence[float]) -> list[int]:
    """Indices from best to worst; ties keep the lower index first (a stable sort)."""
    return sorted(range(len(fitness)), key=lambda i: -fitness[i])


def parent_rank(run_seed: int, truncation: int, generation: int, index: int) -> int:
    """The rank (0 = best) among the previous generation's top ``truncation`` of the parent
    of child ``index`` of ``generation``: drawn uniformly."""
    return seeding.uniform_index(run_seed, seeding.PURPOSE_PARENT, truncation, generation,
                                 index)


def mutation_seed(run_seed: int, generation: int, index: int) -> int:
    """The seed of the mutation that makes child ``index`` of ``generation``."""
    return seeding.derive_seed(run_seed, seeding.PURPOSE_MUTATION, generation, index)


def init_seed(run_seed: int, generation: int, index: int) -> int:
    """The ``init_seed`` of a fresh genome drawn as individual ``index`` of ``generation``."""
    return seeding.derive_seed(run_seed, seeding.PURPOSE_INIT, generation, index)
