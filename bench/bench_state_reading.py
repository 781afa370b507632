"""Reading a Deep GA run's stored state at generation g: every genome's seed list checked
alone (before) against a parent's entries checked once for all its children
(``genome.shared_lineages``), and how often a worker reads it per generation.

The state is the study's MinAtar config (N = 64, T = 8) with lineages built the way the GA
builds them: each generation's 64 genomes are children of 8 parents drawn from the last
generation's genomes, so the lists share prefixes as a real run's do. Timings are medians of
repeated reads of the same JSON text, both paths in the same process.

Usage: python bench/bench_state_reading.py
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import json
import random
import time

from bench_decode import median_ms

from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.genome import Genome
from worker.evolution.population import PopulationState
from worker.phases import without_gc

from _markdown import table, write_section

CONFIG = {"env": {"id": "MinAtar/Breakout-v1"}, "population_size": 64, "truncation": 8,
          "sigma": 0.02}
GENERATIONS = (100, 400, 1000)
REPEATS = 9
DECODE_REPEATS = 31
HEAP = 300_000  # small live lists, as a worker holds: what a garbage collection walks


def lineages(n: int, parents: int, generations: int, rng: random.Random) -> list[Genome]:
    """The population after ``generations`` of truncation selection (parents drawn at random
    among the last generation's genomes: the shape, not the scores, is what reading costs)."""
    population = [Genome(rng.getrandbits(63)) for _ in range(n)]
    for _ in range(generations):
        chosen = rng.sample(population, parents)
        population = [rng.choice(chosen).mutate(rng.getrandbits(63), 0.02, "theta")
                      for _ in range(n)]
    return population


def decode_times(text: str) -> tuple[float, float]:
    """Median ms to decode ``text`` with collection on and paused, the two timed in turn
    within each repeat so that the machine's load drifts through both alike."""
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(DECODE_REPEATS):
        for paused, out in ((False, times[0]), (True, times[1])):
            start = time.perf_counter()
            if paused:
                with without_gc():
                    json.loads(text)
            else:
                json.loads(text)
            out.append(time.perf_counter() - start)
    return tuple(sorted(t)[len(t) // 2] * 1e3 for t in times)


def main() -> None:
    config = RunConfig.model_validate(CONFIG)
    algorithm = build_algorithm(config)
    heap = [[i, str(i)] for i in range(HEAP)]
    rows = []
    for g in GENERATIONS:
        state = algorithm.init().model_dump(mode="json")
        population = lineages(config.population_size, config.truncation, g, random.Random(g))
        state.update(generation=g, population=[p.to_dict() for p in population],
                     elite=population[0].to_dict())
        text = json.dumps(state)
        data = json.loads(text)
        assert algorithm.load_state(data) == PopulationState.model_validate(data)
        decode, decode_paused = decode_times(text)
        alone = median_ms(lambda data=data: PopulationState.model_validate(data), REPEATS)
        shared = median_ms(lambda data=data: algorithm.load_state(data), REPEATS)
        entries = sum(len(p) for p in population)
        rows.append([g, f"{len(text) / 1e6:.2f}", f"{entries:,}", f"{decode:.1f}",
                     f"{decode_paused:.1f}",
                     f"{alone:.1f}", f"{shared:.1f}", f"{alone / shared:.1f}×"])
    body = (
        f"Median of {REPEATS} reads ({DECODE_REPEATS} for the JSON, with and without "
        f"collection in turn), N = {config.population_size}, T = {config.truncation}, in a "
        "process "
        f"holding {HEAP:,} other small lists (a worker's heap is what a garbage collection "
        "walks; workers pause it while they read or write a state, `phases.without_gc`):\n\n"
        + table(["generation", "state JSON (MB)", "mutation entries", "JSON decode (ms)",
                 "JSON decode, collection paused (ms)",
                 "genomes checked alone (ms)", "shared lineages (ms)", "speed-up"], rows)
        + "\n\nHow often a worker reads it. Before: the state was loaded (JSON decoded) by "
          "every chunk job, loaded and parsed by every `enqueue_phase` (after each gather and "
          "each reconcile, every 5 s for every active run) and loaded again by the gather's "
          "`advance_run` to be replaced. Now (worker/phases.py): the database answers the "
          "generation and phase out of the JSON (`crud.run_phase`), a worker parses a "
          "phase's state once and keeps it for its chunk jobs, its gather and its "
          "reconciles, and `advance_run` reads the old state only for a run that stores "
          "dense vectors (ES). On the MinAtar study's two workers (py-spy, 30–40 s each, "
          "2026-12-21): before, at generations 250–330, the state's JSON and "
          "`Genome.from_dict` were ~40% of a worker's samples, the reconciler's thread 18% "
          "and the episodes 34%; after, at generations 700–1,400 (states two to four times "
          "larger), reading states is 14% (JSON 10%, genomes 3%), the reconciler 4% and the "
          "episodes 43%; writing the new state (`model_dump` and its JSON) is ~14%. The "
          "study's system played 2.9k steps/s over six minutes after (20:51–20:57, no other "
          "load), against 1.1k–1.9k/s in the windows measured before, at shorter states "
          "but also shorter episodes, so that ratio is not a clean one.")
    del heap
    write_section("state-reading", "Reading a GA run's stored state", body)
    print(body)


if __name__ == "__main__":
    main()
