"""LunarLander-v3: the Deep GA with the direct encoding (DNE) and with HNE at one frame budget,
against a uniformly random agent. Prints and records the elite's validation mean per run.

Both encodings get the same training frames (``max_frames``): a run stops after the generation
that reaches them, so it may end up to one generation past; the table gives each run's frames.

Usage: python bench/bench_lunarlander.py [frames] [seeds]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import time

import numpy as np
import torch

from worker.evolution import loop
from worker.evolution.config import RunConfig
from worker.evolution.envs import make_env

from _markdown import table, write_section

RANDOM_EPISODES = 100


def config_for(encoding: str, seed: int, frames: int) -> RunConfig:
    return RunConfig.model_validate({
        "env": {"id": "LunarLander-v3"}, "encoding": encoding, "population_size": 128,
        "truncation": 10, "sigma": 0.05, "elite_candidates": 5, "validation_episodes": 10,
        "test_episodes": 100, "max_generations": 100_000, "max_frames": frames, "seed": seed,
        "chunk_size": 128, "eval_slots": 128})


def _hypernetwork() -> str:
    from worker.evolution.architecture import build_architecture
    from worker.evolution.hyper_layout import HyperLayout

    config = config_for("hyper", 0, 1)
    return (f"{config.hyper.form} form, {config.hyper.sizing} sizing: "
            + HyperLayout(build_architecture(config), config.hyper).describe())


def random_agent(episodes: int) -> tuple[float, float]:
    env = make_env(RunConfig.model_validate({"env": {"id": "LunarLander-v3"}}).env)
    env.action_space.seed(0)
    returns = []
    for e in range(episodes):
        env.reset(seed=10_000 + e)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns)), float(np.std(returns))


def main() -> None:
    torch.set_num_threads(1)
    frames = int(sys.argv[1]) if len(sys.argv) > 1 else 500_000
    seeds = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    random_mean, random_std = random_agent(RANDOM_EPISODES)
    rows = []
    for encoding in ("direct", "hyper"):
        for seed in range(1, seeds + 1):
            config = config_for(encoding, seed, frames)
            start = time.perf_counter()
            reports = list(loop.run(config))
            wall = time.perf_counter() - start
            *gens, test = reports
            first, last = gens[0], gens[-1]
            rows.append([
                "DNE" if encoding == "direct" else "HNE", seed, f"{last.genome_size:,}",
                f"{first.elite_validation_mean:.1f}", f"{last.elite_validation_mean:.1f}",
                f"**{test.test_mean:.1f} ± {test.test_std:.1f}**", len(gens),
                f"{last.frames_total:,}", f"{wall:.0f}"])
    body = (f"Uniformly random actions: **{random_mean:.1f} ± {random_std:.1f}** over "
            f"{RANDOM_EPISODES} episodes (solved is 200).\n\n")
    body += table(["encoding", "seed", "genome size", "elite, generation 0",
                   "final elite (validation)", "final elite, 100 test episodes",
                   "generations", "training frames", "wall s"], rows)
    body += (f"\n\nDeep GA, N = 128, T = 10, sigma = 0.05, C = 5, E = 10, one episode per "
             f"individual, a budget of {frames:,} training frames per run, 8-64-64-4 tanh MLP "
             f"(4,996 weights); HNE with today's default hypernetwork ({_hypernetwork()}). "
             "Elite columns are validation means on 10 episodes; the test column is the final "
             "elite on 100 fresh episodes, not counted in the training frames.")
    write_section("lunarlander", "LunarLander-v3: DNE and HNE against a random agent", body)


if __name__ == "__main__":
    main()
