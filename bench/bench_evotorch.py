"""HNE Lab against a peer, EvoTorch, on CartPole-v1: the same MLP (4-64-64-2, tanh), in one
script on one machine, one process each. Two pairs: our Deep GA against EvoTorch's
GeneticAlgorithm (population 64, mutation power 0.05), and our OpenAI-ES against EvoTorch's
PGPE configured as OpenAI-ES (population 40, symmetric sampling, centred ranks, Adam 0.05,
a fixed noise of 0.1: stdev_learning_rate 0). PGPE is the closest of EvoTorch's
distribution-based strategies (it also has SNES, XNES, CEM and CMA-ES): Sehnke et al.'s PGPE
with a frozen stdev is Salimans et al.'s ES, which EvoTorch's documentation says too.

Two figures per system: the wall time and the environment interactions until the elite's mean
over 30 validation episodes reaches 475 (the validation episodes are counted as interactions
for both), and env-steps/s over a fixed number of generations.

EvoTorch is an optional extra: pip install -e ".[bench]" (it pulls in Ray).
Usage: python bench/bench_evotorch.py [generations]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import time

import gymnasium as gym
import numpy as np
import torch

from worker.evolution import loop
from worker.evolution.config import RunConfig

from _markdown import table, write_section

SOLVED = 475.0
VALIDATION_EPISODES = 30
POPULATION = 64
SIGMA = 0.05
MAX_SOLVE_S = 300.0
NETWORK = "Linear(obs_length, 64) >> Tanh() >> Linear(64, 64) >> Tanh() >> Linear(64, act_length)"


ES_POPULATION, ES_SIGMA, ES_LEARNING_RATE = 40, 0.1, 0.05


def hne_config(generations: int, es: bool = False) -> RunConfig:
    if es:
        return RunConfig.model_validate({
            "algorithm": "es", "env": {"id": "CartPole-v1"}, "population_size": ES_POPULATION,
            "es": {"sigma": ES_SIGMA, "learning_rate": ES_LEARNING_RATE},
            "validation_episodes": VALIDATION_EPISODES, "max_generations": generations,
            "chunk_size": ES_POPULATION, "eval_slots": ES_POPULATION, "seed": 1})
    return RunConfig.model_validate({
        "env": {"id": "CartPole-v1"}, "population_size": POPULATION, "truncation": 10,
        "sigma": SIGMA, "elite_candidates": 10, "validation_episodes": VALIDATION_EPISODES,
        "max_generations": generations, "chunk_size": POPULATION, "eval_slots": POPULATION,
        "seed": 1})


def hne_solve(es: bool = False) -> tuple[float, int, int]:
    """Seconds, interactions and generations until the elite's validation mean reaches 475
    (ES: the mean's, validated every generation)."""
    start = time.perf_counter()
    for report in loop.run(hne_config(1000, es)):
        if report.kind == "generation" and report.elite_validation_mean >= SOLVED:
            return time.perf_counter() - start, report.frames_total, report.generation + 1
        if time.perf_counter() - start > MAX_SOLVE_S:
            break
    return float("nan"), 0, 0


def hne_throughput(generations: int, es: bool = False) -> float:
    start = time.perf_counter()
    frames = 0
    for report in loop.run(hne_config(generations, es)):
        if report.kind == "generation":
            frames = report.frames_total
    return frames / (time.perf_counter() - start)


def _validate(policy: torch.nn.Module, seed: int) -> tuple[float, int]:
    """Mean return of one policy over 30 episodes, and the steps they took."""
    envs = gym.make_vec("CartPole-v1", num_envs=VALIDATION_EPISODES, vectorization_mode="sync")
    obs, _ = envs.reset(seed=seed)
    returns = np.zeros(VALIDATION_EPISODES)
    alive = np.ones(VALIDATION_EPISODES, dtype=bool)
    steps = 0
    with torch.no_grad():
        while alive.any():
            actions = policy(torch.as_tensor(obs, dtype=torch.float32)).argmax(-1).numpy()
            obs, reward, terminated, truncated, _ = envs.step(actions)
            steps += int(alive.sum())
            returns += reward * alive
            alive &= ~(terminated | truncated)
    envs.close()
    return float(returns.mean()), steps


def _evotorch(es: bool = False):
    from evotorch.algorithms import PGPE, GeneticAlgorithm
    from evotorch.neuroevolution import VecGymNE
    from evotorch.operators import GaussianMutation

    problem = VecGymNE("CartPole-v1", NETWORK, num_episodes=1, num_actors=None)
    if es:
        return problem, PGPE(problem, popsize=ES_POPULATION,
                             center_learning_rate=ES_LEARNING_RATE, stdev_learning_rate=0.0,
                             stdev_init=ES_SIGMA, optimizer="adam", ranking_method="centered",
                             symmetric=True)
    searcher = GeneticAlgorithm(problem, operators=[GaussianMutation(problem, stdev=SIGMA)],
                                popsize=POPULATION)
    return problem, searcher


def evotorch_solve(es: bool = False) -> tuple[float, int, int]:
    """As ``hne_solve``; for PGPE the validated policy is its center (its mean), as ours."""
    torch.manual_seed(1)
    start = time.perf_counter()
    problem, searcher = _evotorch(es)
    extra = 0
    for generation in range(1, 100_000):
        searcher.step()
        best = searcher.status["center"] if es else searcher.status["pop_best"]
        score, steps = _validate(problem.to_policy(best), seed=generation)
        extra += steps
        if score >= SOLVED:
            return time.perf_counter() - start, problem.interaction_count + extra, generation
        if time.perf_counter() - start > MAX_SOLVE_S:
            break
    return float("nan"), 0, 0


def evotorch_throughput(generations: int, es: bool = False) -> float:
    torch.manual_seed(1)
    start = time.perf_counter()
    problem, searcher = _evotorch(es)
    for _ in range(generations):
        searcher.step()
    return problem.interaction_count / (time.perf_counter() - start)


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    torch.set_num_threads(1)
    ours_solve, theirs_solve = hne_solve(), evotorch_solve()
    ours_rate, theirs_rate = hne_throughput(generations), evotorch_throughput(generations)
    import evotorch

    throughput, time_ratio = ours_rate / theirs_rate, ours_solve[0] / theirs_solve[0]
    rows = [
        ["HNE Lab (in-process loop)", f"{ours_solve[0]:.1f}", f"{ours_solve[1]:,}",
         ours_solve[2], f"{ours_rate:,.0f}", "", ""],
        [f"EvoTorch {evotorch.__version__} (GeneticAlgorithm + VecGymNE)",
         f"{theirs_solve[0]:.1f}", f"{theirs_solve[1]:,}", theirs_solve[2],
         f"{theirs_rate:,.0f}", "", ""],
        ["HNE Lab ÷ EvoTorch, throughput", "", "", "", f"**{throughput:.1f}×**", "≥ 10×",
         "yes" if throughput >= 10 else "no"],
        ["HNE Lab ÷ EvoTorch, wall time to solve", f"**{time_ratio:.2f}×**",
         f"{ours_solve[1] / max(theirs_solve[1], 1):.2f}× the interactions", "", "", "< 1×",
         "yes" if time_ratio < 1 else "no"],
    ]
    body = table(["system", "wall s to elite ≥ 475", "interactions to elite ≥ 475",
                  "generations", f"env-steps/s over {generations} generations", "goal", "met"],
                 rows)
    body += (f"\n\nCartPole-v1, the same 4-64-64-2 tanh MLP, N = {POPULATION}, sigma = "
             f"{SIGMA}, one process and one torch thread each, seed 1. The elite score is the "
             f"mean over {VALIDATION_EPISODES} validation episodes of the generation's elite "
             "for both (for EvoTorch: its population best, validated by this script on "
             f"{VALIDATION_EPISODES} vectorised episodes whose steps are added to its count). "
             "The systems differ in what they start from: the Deep GA initialises every "
             "genome at the policy's init distribution (and so often starts with a solver on "
             "CartPole), EvoTorch's neuro-evolution problems start all weights in ±1e-5 and "
             "must grow them by mutation; its GA is elitist over parents and children and "
             "re-evaluates every solution each generation. The throughput also depends on "
             "episode lengths: EvoTorch's early near-zero networks end their episodes within a "
             "few dozen steps, where per-episode costs weigh most, while the GA's population "
             "here plays mostly long episodes. EvoTorch ran with `num_actors=None` (in the main "
             "process, no Ray actors), so both systems used one process.")
    write_section("evotorch", "Against a peer: EvoTorch on CartPole-v1", body)
    es_section(generations)


def es_section(generations: int) -> None:
    """Our OpenAI-ES against EvoTorch's PGPE set up as OpenAI-ES, measured in the same run."""
    import evotorch

    ours_solve, theirs_solve = hne_solve(es=True), evotorch_solve(es=True)
    ours_rate = hne_throughput(generations, es=True)
    theirs_rate = evotorch_throughput(generations, es=True)
    rows = [
        ["HNE Lab OpenAI-ES (in-process loop)", f"{ours_solve[0]:.1f}", f"{ours_solve[1]:,}",
         ours_solve[2], f"{ours_rate:,.0f}"],
        [f"EvoTorch {evotorch.__version__} (PGPE as OpenAI-ES + VecGymNE)",
         f"{theirs_solve[0]:.1f}", f"{theirs_solve[1]:,}", theirs_solve[2],
         f"{theirs_rate:,.0f}"],
        ["HNE Lab ÷ EvoTorch", f"**{ours_solve[0] / theirs_solve[0]:.2f}×**",
         f"{ours_solve[1] / max(theirs_solve[1], 1):.2f}×", "",
         f"**{ours_rate / theirs_rate:.1f}×**"],
    ]
    body = table(["system", "wall s to mean ≥ 475", "interactions to mean ≥ 475",
                  "generations", f"env-steps/s over {generations} generations"], rows)
    body += (f"\n\nCartPole-v1, the same 4-64-64-2 tanh MLP, {ES_POPULATION // 2} mirrored "
             f"pairs, noise {ES_SIGMA} (fixed), Adam with step {ES_LEARNING_RATE}, centred "
             "ranks, one process and one torch thread each, seed 1. The score is the mean's "
             f"(PGPE's center's) over {VALIDATION_EPISODES} validation episodes each "
             "generation, counted as interactions for both. Ours adds L2 weight decay 0.005 "
             "(OpenAI's) and starts its mean at the policy's init distribution; PGPE's center "
             "starts in VecGymNE's ±1e-5 and its estimate divides the pair differences by 2, "
             "which Adam's normalised step makes irrelevant. A one-seed comparison: the wall "
             "times say what each system costs here, not which algorithm learns faster.")
    write_section("evotorch-es", "Against a peer: EvoTorch's PGPE as OpenAI-ES on CartPole-v1",
                  body)


if __name__ == "__main__":
    main()
