"""An elite's lineage retraced from stored fitness alone: every mutation of its seed list met
once, in order, at the generation and index that drew its seed; the same walk whether the
generations' selections were stored or not; a generation's family tree as the GA made it."""

from __future__ import annotations

import itertools

import pytest

from tests.factories import make_config
from worker.evolution import lineage, loop
from worker.evolution.exceptions import LineageError
from worker.evolution.genome import Genome
from worker.evolution.reports import GenerationReport
from worker.evolution.selection import mutation_seed

# Acrobot keeps improving over a few generations (CartPole is solved in one), so its elites
# gather several mutations and pass through carried elites (seeds 3 and 4: checked).
ACROBOT = {"id": "Acrobot-v1"}


def _reports(config) -> list[GenerationReport]:
    return [r for r in loop.run(config) if isinstance(r, GenerationReport)]


def _walk(config, reports, stored: bool) -> list[lineage.Ancestor]:
    by_g = {r.generation: r for r in reports}
    selection = {g: {"elite_index": r.elite_index, "candidates": [
        c.model_dump() for c in r.candidates]} for g, r in by_g.items()} if stored else {}
    return lineage.ancestry(config.seed, config.truncation, config.validation_split[0],
                            Genome.from_dict(reports[-1].elite), reports[-1].generation,
                            lambda g: by_g[g].fitness, selection.get,
                            {g: r.elite_validation_mean for g, r in by_g.items()})


def _where_drawn(config, seed: int) -> tuple[int, int]:
    """The (generation, index) whose mutation seed this is, found by brute force."""
    for g in range(1, config.max_generations):
        for j in range(config.population_size):
            if mutation_seed(config.seed, g, j) == seed:
                return g, j
    raise AssertionError(f"seed {seed} was drawn by no child")


@pytest.mark.parametrize("encoding", ["direct", "hyper"])
def test_the_walk_meets_every_mutation_of_the_elite_in_order_where_its_seed_was_drawn(
        encoding):
    config = make_config(max_generations=6, encoding=encoding, seed=3, env=ACROBOT)
    reports = _reports(config)
    steps = _walk(config, reports, stored=True)
    elite = Genome.from_dict(reports[-1].elite)
    assert [a.generation for a in steps] == list(range(len(reports)))
    made = [a for a in steps if a.made_by == "mutation"]
    assert [a.mutation for a in made] == list(elite.mutations) and len(made) >= 2
    assert [a.position for a in made] == list(range(len(elite.mutations)))
    for a in made:
        assert (a.generation, a.index) == _where_drawn(config, a.mutation.seed)
    assert steps[0].made_by == "init" and steps[-1].elite is True
    # An ancestor's fitness and rank are its generation's stored ones.
    for a in steps:
        fitness = reports[a.generation].fitness
        assert a.fitness == fitness[a.index]
        assert a.rank == sorted(range(len(fitness)), key=lambda i: -fitness[i]).index(a.index)
    # A carried elite is individual 0, and it was the elite of the generation before.
    for before, after in itertools.pairwise(steps):
        if after.made_by == "elite":
            assert after.index == 0 and reports[before.generation].elite_index == before.index
            assert before.elite is True and before.validation_mean == \
                reports[before.generation].elite_validation_mean


def test_a_run_stored_before_selections_were_kept_walks_the_same_line():
    config = make_config(max_generations=6, seed=4, env=ACROBOT)
    reports = _reports(config)
    new, old = _walk(config, reports, stored=True), _walk(config, reports, stored=False)
    shape = [(a.generation, a.index, a.made_by, a.mutation, a.parent_rank) for a in new]
    assert shape == [(a.generation, a.index, a.made_by, a.mutation, a.parent_rank)
                     for a in old]
    # What an older run can say of an ancestor: elite only where the walk shows it.
    for a, b in zip(new, old, strict=True):
        assert b.elite in (a.elite, None)
        assert b.validation_mean in (a.validation_mean, None)
    assert old[-1].elite is True


def test_a_family_tree_is_the_previous_top_t_and_the_children_they_had():
    config = make_config(max_generations=4, seed=7)
    reports = _reports(config)
    steps = _walk(config, reports, stored=True)
    g = 2
    tree = lineage.family(config.seed, config.truncation, g, reports[g - 1].fitness,
                          reports[g].fitness)
    fitness = reports[g - 1].fitness
    top = sorted(range(len(fitness)), key=lambda i: -fitness[i])[: config.truncation]
    assert [p["index"] for p in tree["parents"]] == top
    assert sum(p["children"] for p in tree["parents"]) == config.population_size - 1
    assert [c["index"] for c in tree["children"]] == list(range(1, config.population_size))
    child = steps[g]
    if child.made_by == "mutation":
        assert tree["children"][child.index - 1]["parent"] == steps[g - 1].index
    with pytest.raises(LineageError):
        lineage.family(config.seed, config.truncation, 0, [], reports[0].fitness)


def test_an_elite_that_is_not_a_deep_ga_runs_is_refused():
    config = make_config(max_generations=3, seed=2)
    reports = _reports(config)
    by_g = {r.generation: r for r in reports}
    stranger = Genome(12345).mutate(99, 0.1, "theta")
    with pytest.raises(LineageError):
        lineage.ancestry(config.seed, config.truncation, config.validation_split[0], stranger,
                         2, lambda g: by_g[g].fitness, {}.get, {})
