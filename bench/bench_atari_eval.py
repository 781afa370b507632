"""Frostbite with the Nature-DQN: evaluation frames/s of 16 different nets vs random actions.

Both loops drive the same preprocessed environments (noop starts, frame-skip 4 with max-pool,
84x84 grey, 4-frame stack), one gymnasium env per slot. The baseline picks random actions; the
engine runs one grouped convolution per conv layer and one ``baddbmm`` per dense layer over the
16 different policies. Usage: python bench/bench_atari_eval.py [slots] [agent steps]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import time

import numpy as np
import torch

from worker.evolution.config import RunConfig
from worker.evolution.envs import GymPool
from worker.evolution.evaluation import Evaluator
from worker.evolution.genome import Genome

from _markdown import table, write_section

GOAL = 0.5


def config_for(slots: int, steps: int) -> RunConfig:
    return RunConfig.model_validate({
        "env": {"id": "ALE/Frostbite-v5", "max_episode_frames": steps * 4},
        "population_size": slots, "truncation": 1, "elite_candidates": 1,
        "eval_slots": slots, "sigma": 0.005})


def random_actions(config: RunConfig, slots: int, steps: int) -> float:
    pool = GymPool(config.env, slots)
    for slot in range(slots):
        pool.start(slot, 100 + slot)
    rng = np.random.default_rng(0)
    live = np.arange(slots)
    frames, start = 0, time.perf_counter()
    for _ in range(steps):
        _, _, dones = pool.step(live, rng.integers(0, 18, slots))
        frames += 4 * slots
        for slot in np.flatnonzero(dones):
            pool.start(int(slot), int(rng.integers(1 << 30)))
    rate = frames / (time.perf_counter() - start)
    pool.close()
    return rate


def engine(config: RunConfig, slots: int) -> tuple[float, float, int]:
    evaluator = Evaluator(config)
    genomes = [Genome(i).mutate(1000 + i, 0.005, "theta") for i in range(slots)]
    seeds = [[100 + i] for i in range(slots)]
    result = evaluator.evaluate(genomes, seeds)
    evaluator.close()
    return result.frames / result.wall_s, result.frames / (result.wall_s - result.decode_s), \
        result.frames


def main() -> None:
    torch.set_num_threads(1)
    slots = int(sys.argv[1]) if len(sys.argv) > 1 else 16
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    config = config_for(slots, steps)
    baseline = random_actions(config, slots, steps)
    ours, ours_no_decode, frames = engine(config, slots)
    rows = [[slots, f"{frames:,}", f"{baseline:,.0f}", f"{ours:,.0f}", f"{ours_no_decode:,.0f}",
             f"**{ours / baseline:.2f}×**", "yes" if ours / baseline >= GOAL else "no"]]
    body = table(["slots (different nets)", "engine frames", "random actions, frames/s",
                  "engine frames/s", "engine frames/s without decode", "engine ÷ random",
                  f"goal ≥ {GOAL}×"], rows)
    body += (f"\n\nEpisodes capped at {steps} agent steps ({steps * 4} frames); 1 torch thread. "
             "The engine's figure is the whole `Evaluator.evaluate` call, including decoding "
             f"{slots} genomes of 1,693,362 parameters each from their seeds (not cached).")
    write_section("atari-eval", "Frostbite: batched Nature-DQN evaluation", body)


if __name__ == "__main__":
    main()
