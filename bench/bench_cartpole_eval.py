"""CartPole-v1 evaluation throughput: N different 4-64-64-2 MLPs vs one shared MLP vs env alone.

The shared-policy loop (one plain matrix product per layer over the whole vectorised env) is the
upper bound for any batched design; the engine's batched evaluation of N *different* policies
is measured against it in the same process. Usage: python bench/bench_cartpole_eval.py [N]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import time

import numpy as np
import torch
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

from worker.evolution import loop
from worker.evolution.algorithms import build_algorithm
from worker.evolution.ask_tell import Phase
from worker.evolution.evaluation import Evaluator
from worker.evolution.presets import get_preset

from _markdown import table, write_section

GOAL = 0.5
REPEATS = 3


def env_alone(n: int, steps: int) -> float:
    env = CartPoleVectorEnv(num_envs=n)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [rng.integers(0, 2, n) for _ in range(64)]
    start = time.perf_counter()
    for t in range(steps):
        env.step(actions[t % 64])
    return n * steps / (time.perf_counter() - start)


def shared_policy(n: int, steps: int) -> float:
    env = CartPoleVectorEnv(num_envs=n)
    obs, _ = env.reset(seed=0)
    g = torch.Generator().manual_seed(0)
    w1, w2, w3 = (torch.randn(4, 64, generator=g) / 2, torch.randn(64, 64, generator=g) / 8,
                  torch.randn(64, 2, generator=g) / 8)
    b1, b2, b3 = torch.zeros(64), torch.zeros(64), torch.zeros(2)
    start = time.perf_counter()
    with torch.no_grad():
        for _ in range(steps):
            x = torch.from_numpy(obs)
            h = torch.tanh(torch.addmm(b1, x, w1))
            h = torch.tanh(torch.addmm(b2, h, w2))
            actions = torch.addmm(b3, h, w3).argmax(1).numpy()
            obs, *_ = env.step(actions)
    return n * steps / (time.perf_counter() - start)


def population(n: int, generations: int):
    """A realistic mid-run population: the GA's generation ``generations`` on CartPole."""
    config = get_preset("cartpole-quick").config.with_overrides(
        {"population_size": n, "eval_slots": n, "chunk_size": n, "seed": 1,
         "validation_episodes": 5, "max_generations": generations + 1})
    algorithm, evaluator = build_algorithm(config), Evaluator(config)
    state = algorithm.init()
    while state.generation < generations or state.phase != Phase.EVALUATE:
        task = algorithm.ask(state)
        state, _ = algorithm.tell(state, task, loop.evaluate_task(evaluator, task, n))
    return config, algorithm.ask(state)


def engine(config, task, episodes: int) -> tuple[float, int]:
    evaluator = Evaluator(config)
    seeds = [[1000 * i + e for e in range(episodes)] for i in range(len(task.genomes))]
    evaluator.evaluate(task.genomes, seeds)  # decode once: the cache holds the population
    start = time.perf_counter()
    result = evaluator.evaluate(task.genomes, seeds)
    return result.steps / (time.perf_counter() - start), result.steps


def main() -> None:
    torch.set_num_threads(1)
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 256
    alone = max(env_alone(n, 2000) for _ in range(REPEATS))
    shared = max(shared_policy(n, 2000) for _ in range(REPEATS))
    rows = []
    for generations, episodes, slots in ((3, 8, n), (3, 8, 64), (0, 1, n), (3, 1, n)):
        config, task = population(n, generations)
        config = config.with_overrides({"eval_slots": slots})
        ours, steps = max(engine(config, task, episodes) for _ in range(REPEATS))
        rows.append([f"generation {generations}", episodes, slots, f"{steps:,}",
                     f"{ours / 1e6:.3f}M", f"**{ours / shared:.2f}×**", f"{ours / alone:.2f}×",
                     "yes" if ours / shared >= GOAL else "no"])
    body = (f"Baselines, {n} envs in gymnasium's `CartPoleVectorEnv`: env alone with random "
            f"actions **{alone / 1e6:.2f}M steps/s**; one shared 4-64-64-2 MLP in the loop "
            f"(one `addmm` per layer) **{shared / 1e6:.2f}M steps/s**.\n\n")
    body += table(["population of the GA", "episodes each", "eval_slots", "live env steps",
                   f"engine, {n} different MLPs", "engine ÷ shared", "engine ÷ env alone",
                   f"goal ≥ {GOAL}×"], rows)
    body += (f"\n\nN = {n} individuals, 1 torch thread, best of {REPEATS}. 'Live env steps' "
             "counts only steps of unfinished episodes (what the engine must do); the baselines "
             "step a never-ending autoresetting vector env. The engine's figure is the whole "
             "`Evaluator.evaluate` call (parents cached, as in a worker). With one episode per "
             "individual a generation's wall time is set by its longest episode (500 steps), "
             "which the baselines never pay; 8 episodes each keep the slots full.")
    write_section("cartpole-eval", "CartPole-v1: batched evaluation of different policies",
                  body)


if __name__ == "__main__":
    main()
