"""Validation sized to the population, before and after: the same frame budget, N = 64, with
the old defaults (C = 10 candidates x E = 30 episodes, episodes to the env's time limit) and
with C and E unset (sized by worker/evolution/config/budget.py's rule) and the env's default
episode cap, on BipedalWalker-v3 (the paper's next env) and LunarLander-v3, 3 seeds each.

Each run evolves in this process's pool (two at a time), then its final elite is tested on
fresh episodes (not counted in the budget). Writes its table into docs/RESULTS.md.
Usage: python bench/validation_split.py [budget_frames]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import json
import statistics
import sys
import time
from multiprocessing import get_context

from worker.evolution import loop
from worker.evolution.config import RunConfig
from worker.evolution.environments import get_spec
from worker.evolution.presets import defaults_for_env
from worker.evolution.reports import GenerationReport, TestReport

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

OUT = RESULTS.parent / "results" / "validation-split.json"

ENVS = ("BipedalWalker-v3", "LunarLander-v3")
SEEDS = 3
POPULATION = 64
TEST_EPISODES = 20


def settings(env_id: str) -> dict[str, dict]:
    """The two defaults compared: before this change, and now (what a new run stores)."""
    limit = get_spec(env_id).max_episode_steps * get_spec(env_id).frame_skip
    return {"before: C 10 × E 30, no cap": {"elite_candidates": 10, "validation_episodes": 30,
                                            "env": {"max_episode_frames": limit}},
            "after: C, E and cap unset": {}}


def config_for(env_id: str, setting: dict, seed: int, budget: int) -> RunConfig:
    base = defaults_for_env(env_id)
    base.update(population_size=POPULATION, max_generations=100_000, max_frames=budget,
                test_episodes=TEST_EPISODES, seed=seed, chunk_size=POPULATION)
    merged = {**base, **setting, "env": {**base["env"], **setting.get("env", {})}}
    return RunConfig.model_validate(merged).resolved()


def one_run(args: tuple[str, str, dict, int, int]) -> dict:
    env_id, label, setting, seed, budget = args
    import torch

    torch.set_num_threads(1)
    config = config_for(env_id, setting, seed, budget)
    start = time.perf_counter()
    generations, test, frames, validation = 0, None, 0, 0
    for report in loop.run(config):
        if isinstance(report, GenerationReport):
            generations, frames = generations + 1, report.frames_total
            validation += report.frames_validation
        elif isinstance(report, TestReport):
            test = report.test_mean
    c, e = config.validation_split
    return {"env": env_id, "setting": label, "seed": seed, "generations": generations,
            "test": test, "frames": frames, "validation_share": validation / frames,
            "split": f"{c} × {e}", "cap": config.env.max_episode_frames,
            "wall_s": time.perf_counter() - start}


def main() -> None:
    budget = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    jobs = [(env, label, setting, seed, budget) for env in ENVS
            for label, setting in settings(env).items() for seed in range(SEEDS)]
    start = time.perf_counter()
    with get_context("spawn").Pool(2) as pool:
        results = pool.map(one_run, jobs, chunksize=1)
    OUT.write_text(json.dumps(results, indent=1) + "\n")  # every run's figures, kept
    rows = []
    for env in ENVS:
        for label in settings(env):
            mine = [r for r in results if r["env"] == env and r["setting"] == label]
            scores = [r["test"] for r in mine]
            cap = mine[0]["cap"]
            rows.append([env, label, mine[0]["split"],
                         "time limit" if cap is None else f"{cap:,}",
                         ", ".join(str(r["generations"]) for r in mine),
                         f"{statistics.mean(r['validation_share'] for r in mine):.0%}",
                         f"{statistics.mean(scores):.1f}",
                         ", ".join(f"{s:.1f}" for s in scores)])
    body = table(["env", "defaults", "C × E", "episode cap (frames)",
                  "generations reached (seeds 0, 1, 2)", "validation's share of the frames",
                  f"final elite's test mean ({TEST_EPISODES} episodes), mean of seeds",
                  "per seed"], rows)
    body += (f"\n\nPer-run figures: [results/{OUT.name}](results/{OUT.name}). "
             f"N = {POPULATION}, the CLI's box2d defaults otherwise (T = 20, sigma = 0.02, "
             f"2 episodes per individual), a budget of {budget:,} training frames per run "
             "(validation included; the test episodes are not counted), in-process runs two at "
             f"a time; {len(jobs)} runs in {(time.perf_counter() - start) / 60:.0f} minutes. "
             "'before' is what `hne evolve --env ID --population 64` ran until C and E became "
             "unset by default (the biped played to its 1,600-step time limit); 'after' is what "
             "it runs now: C and E sized to N and to the env's measured episode lengths "
             "(worker/evolution/episode_priors.json), and the biped's default 1,000-frame cap.")
    write_section("validation-split", "Validation sized to the population: before and after",
                  body, doc=RESULTS, header=RESULTS_HEADER)


if __name__ == "__main__":
    main()
