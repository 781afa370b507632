"""An elite's ancestry and a generation's family tree, retraced exactly from what a run stores.

A Deep GA child is a pure function of the run's seed, its coordinates and the previous
generation's training fitness (``selection.py``): child j of generation g has the parent of
rank ``parent_rank(seed, T, g, j)`` among g-1's top T by fitness, and the mutation of seed
``mutation_seed(seed, g, j)``; individual 0 of every later generation is the previous elite,
unchanged. So the stored fitness of every generation is enough to walk an elite back to
generation 0, and the walk is checked against the elite's own seed list: each mutation met on
the way must be the genome's next one back (seed, in order), and the walk must end at the
genome's ``init_seed`` with nothing left over. A run whose seeds do not match (random search,
ES, or results that are not this run's) raises LineageError rather than drawing a tree.

Which individual was a generation's elite is stored for runs since the ``selection`` field
(the elite's index and every candidate's validation score); for older runs it is inferred:
the previous elite met on the walk is a prefix of the final elite's seed list, found among
that generation's top C candidates by its last mutation's seed. Older runs therefore show the
same ancestry and trees, but an ancestor's validation score only where it was its
generation's elite, and whether an ancestor was its generation's elite only where the walk
shows it (the generation it was carried from, and the last).

Uber's VINE (Visual Inspector for NeuroEvolution) is the nearest anchor: it shows a
population's behaviour over generations; no tool we know shows a seed-list genome's ancestry.
Torch-free: the API runs it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .exceptions import LineageError
from .genome import Genome, Mutation
from .selection import init_seed, mutation_seed, parent_rank, rank

Fitness = Callable[[int], Sequence[float]]  # a generation's training fitness, by index
Selection = Callable[[int], dict[str, Any] | None]  # a generation's stored selection, if any


@dataclass(frozen=True)
class Ancestor:
    """The elite's ancestor in one generation."""

    generation: int
    index: int
    rank: int  # by training fitness in its generation, 0 = the best
    fitness: float
    made_by: str  # "init" (generation 0), "mutation" (a child of this generation) or
    # "elite" (the previous generation's elite, carried unchanged)
    mutation: Mutation | None  # the mutation that made it, for "mutation"
    position: int | None  # that mutation's place in the elite's seed list (0 = the first)
    parent_rank: int | None  # its parent's rank among the previous generation's top T
    elite: bool | None  # whether it was its generation's elite (None: not stored)
    validation_mean: float | None  # its validation score, where it was scored and stored


def _elite_index(run_seed: int, generation: int, prefix: Genome, fitness: Sequence[float],
                 candidates: int) -> int:
    """Where ``prefix`` (an elite of ``generation``) stood in its population: a child of
    this generation among the top C, or individual 0 (carried from the one before)."""
    if generation == 0:
        for j in rank(fitness)[:candidates]:
            if not prefix.mutations and init_seed(run_seed, 0, j) == prefix.init_seed:
                return j
    elif prefix.mutations:
        last = prefix.mutations[-1].seed
        for j in rank(fitness)[:candidates]:
            if j != 0 and mutation_seed(run_seed, generation, j) == last:
                return j
        return 0
    else:
        return 0
    raise LineageError(f"generation {generation}: the elite's seeds match none of its top "
                       f"{candidates} candidates")


def _candidate_score(selection: dict[str, Any] | None, index: int) -> float | None:
    for candidate in (selection or {}).get("candidates", []):
        if candidate["index"] == index:
            return float(candidate["validation_mean"])
    return None


def ancestry(run_seed: int, truncation: int, candidates: int, elite: Genome, last: int,
             fitness_of: Fitness, selection_of: Selection,
             elite_scores: dict[int, float]) -> list[Ancestor]:
    """The elite of generation ``last`` and its ancestor in every generation before, oldest
    first. ``elite_scores``: each generation's elite validation mean (stored for all runs)."""
    g, k = last, len(elite.mutations)
    stored = selection_of(g)
    j = stored["elite_index"] if stored else _elite_index(
        run_seed, g, elite, fitness_of(g), candidates)
    carried_into = True  # the elite of ``last`` is its generation's elite
    ranks: dict[int, list[int]] = {}  # each generation ranked once: the walk reads it twice

    def order(generation: int) -> list[int]:
        if generation not in ranks:
            ranks[generation] = rank(fitness_of(generation))
        return ranks[generation]

    steps: list[Ancestor] = []
    while True:
        fitness = fitness_of(g)
        selection = selection_of(g) if g != last else stored
        is_elite = (selection["elite_index"] == j) if selection else (True if carried_into
                                                                         else None)
        score = elite_scores.get(g) if is_elite else _candidate_score(selection, j)
        common = {"generation": g, "index": j, "rank": order(g).index(j),
                  "fitness": float(fitness[j]), "elite": is_elite, "validation_mean": score}
        if g == 0:
            if k != 0 or init_seed(run_seed, 0, j) != elite.init_seed:
                raise LineageError("generation 0: the walk does not reach the elite's "
                                   "init_seed (is this a Deep GA run's elite?)")
            steps.append(Ancestor(made_by="init", mutation=None, position=None,
                                  parent_rank=None, **common))
            break
        if j == 0:  # the previous elite, carried unchanged
            steps.append(Ancestor(made_by="elite", mutation=None, position=None,
                                  parent_rank=None, **common))
            prefix = Genome(elite.init_seed, elite.mutations[:k], elite.base)
            previous = selection_of(g - 1)
            j = previous["elite_index"] if previous else _elite_index(
                run_seed, g - 1, prefix, fitness_of(g - 1), candidates)
            g, carried_into = g - 1, True
            continue
        if k == 0 or elite.mutations[k - 1].seed != mutation_seed(run_seed, g, j):
            raise LineageError(f"generation {g}: individual {j}'s mutation is not the elite's "
                               "next one back (is this a Deep GA run's elite?)")
        k -= 1
        drawn = parent_rank(run_seed, truncation, g, j)
        steps.append(Ancestor(made_by="mutation", mutation=elite.mutations[k], position=k,
                              parent_rank=drawn, **common))
        j = order(g - 1)[drawn]
        g, carried_into = g - 1, False
    return steps[::-1]


def family(run_seed: int, truncation: int, generation: int, previous: Sequence[float],
           current: Sequence[float]) -> dict[str, Any]:
    """Generation ``generation``'s population as children of the one before: its top T
    parents (index, rank, fitness, how many children each had) and every child (index, its
    parent's index, fitness); child 0 is the previous elite (``carried``), whose index there
    the caller knows from the ancestry or the stored selection."""
    if generation < 1:
        raise LineageError("generation 0 has no parents: it is drawn fresh")
    t = min(truncation, len(previous))
    top = rank(previous)[:t]
    children = [{"index": j, "parent": top[parent_rank(run_seed, t, generation, j)],
                 "fitness": float(current[j])} for j in range(1, len(current))]
    counts = {i: 0 for i in top}
    for child in children:
        counts[child["parent"]] += 1
    return {"generation": generation,
            "parents": [{"index": i, "rank": r, "fitness": float(previous[i]),
                         "children": counts[i]} for r, i in enumerate(top)],
            "children": children, "carried": {"index": 0, "fitness": float(current[0])}}
