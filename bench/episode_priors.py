"""Measures how long episodes of generation 0 are, per environment: the priors of the cost
estimate (worker/evolution/cost.py) that the form, `hne evolve --dry-run` and the API show
before a run starts.

For each env: generation 0 of its default run (the CLI's defaults for its family, N = 64, C and
E unset so sized by the rule) on a few seeds, in this process; the frames per training
episode, and per validation episode of the elite candidates, averaged over the seeds' episodes.
Writes worker/evolution/episode_priors.json; ``--missing`` measures only the envs it lacks
and keeps the others as they were measured (each added one records its commit).
Usage: python bench/episode_priors.py [seeds] [--missing]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import json
import subprocess
import sys
import time

from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.environments import ENVIRONMENTS
from worker.evolution.episode_priors import PRIORS
from worker.evolution.evaluation import Evaluator
from worker.evolution.loop import evaluate_task
from worker.evolution.presets import defaults_for_env

POPULATION = 64
ATARI = ("ALE/Frostbite-v5",)  # the paper's game; other Atari games fall back to a rough guess
ATARI_POPULATION = 12  # the studies' N: an Atari generation 0 takes minutes


def generation_0(config: RunConfig) -> tuple[int, int, int, int]:
    """(training episodes, their frames, validation episodes, their frames) of generation 0."""
    algorithm, evaluator = build_algorithm(config), Evaluator(config)
    state = algorithm.init()
    counts = []
    for _ in range(2):  # evaluate, then validate
        task = algorithm.ask(state)
        result = evaluate_task(evaluator, task, config.chunk_size_for(task.phase))
        counts += [sum(len(s) for s in task.seeds), result.frames]
        state, _ = algorithm.tell(state, task, result)
    evaluator.close()
    return tuple(counts)


def measure(env_id: str, seeds: int) -> dict:
    overrides = defaults_for_env(env_id)
    population = ATARI_POPULATION if env_id in ATARI else POPULATION
    overrides.update(population_size=population, episodes_per_individual=1,
                     truncation=min(overrides.get("truncation", 10), population),
                     chunk_size=population, elite_candidates=None, validation_episodes=None)
    totals = [0, 0, 0, 0]
    start = time.perf_counter()
    for seed in range(seeds):
        config = RunConfig.model_validate({**overrides, "seed": seed}).resolved()
        totals = [a + b for a, b in zip(totals, generation_0(config), strict=True)]
    return {"train_episode_frames": round(totals[1] / totals[0], 1),
            "validation_episode_frames": round(totals[3] / totals[2], 1),
            "episode_cap_frames": config.env.step_limit * ENVIRONMENTS[env_id].frame_skip,
            "population": population, "seeds": seeds,
            "measured_s": round(time.perf_counter() - start, 1)}


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--missing"]
    seeds = int(args[0]) if args else 5
    missing = "--missing" in sys.argv
    envs = [e for e, spec in ENVIRONMENTS.items() if not spec.is_atari or e in ATARI]
    old = json.loads(PRIORS.read_text()) if missing else {"envs": {}}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    measured = {}
    for env_id in envs:
        if env_id in old["envs"]:
            measured[env_id] = old["envs"][env_id]
            continue
        found = measure(env_id, seeds if env_id not in ATARI else min(seeds, 3))
        measured[env_id] = found if not missing else {**found, "commit": commit}
        print(env_id, measured[env_id], flush=True)
        if missing:  # the file keeps every env, so a stopped run keeps what it measured
            write(measured, seeds, commit, old["about"])
    write(measured, seeds, commit, old["about"] if missing else None)


def write(measured: dict, seeds: int, commit: str, kept: str | None) -> None:
    """The file, replaced whole (a reader never sees half of it)."""
    about = ("Frames per episode in generation 0 of each env's default run, training and "
             "validation (the elite candidates'); written by `python "
             f"bench/episode_priors.py {seeds}` at commit {commit}.")
    if kept is not None:
        about = (kept.split(" Envs with a commit")[0] + " Envs with a commit of their own were "
                 "added by `python bench/episode_priors.py N --missing` (N: their seeds; the "
                 "others kept as measured).")
    partial = PRIORS.with_suffix(".json.partial")
    partial.write_text(json.dumps({"about": about, "envs": measured}, indent=2) + "\n")
    partial.replace(PRIORS)


if __name__ == "__main__":
    main()
