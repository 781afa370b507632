"""Small Atari jobs (a replay, a validation of a few episodes): two lanes, as before issue 32,
against one lane, the rule now for a job of at most half a convolution block of slots.

In two lanes each lane's convolutions run on a block of ``CONV_BLOCK`` rows, padded: 3
episodes cost two blocks of 8 where one would do. One lane gives up the overlap of one lane's
forward with the other's emulation. Each figure is ``Evaluator.evaluate`` of one Frostbite
genome (DNE, fp32) on k episodes, both ways in turn, ``ROUNDS`` times; the returns must be the
same both ways (the split changes no result under fp32).

Usage: python bench/bench_small_jobs.py [agent steps per episode]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import statistics
import sys

import torch

from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator
from worker.evolution.genome import Genome
from worker.evolution.lanes import split

from _markdown import table, write_section

ROUNDS = 3
EPISODES = (2, 3, 4, 5, 8)


class TwoLanes(Evaluator):
    """The rule before issue 32: any job of two or more slots in two lanes."""

    def lane_sizes(self, episodes: int) -> list[int]:
        n_slots = min(self.config.eval_slots, episodes)
        return split(n_slots, min(self._lanes, n_slots))


class OneLane(Evaluator):
    """Every job in one lane (what the rule now does up to half a block)."""

    def lane_sizes(self, episodes: int) -> list[int]:
        return [min(self.config.eval_slots, episodes)]


def config_for(steps: int) -> RunConfig:
    return RunConfig.model_validate({
        "env": {"id": "ALE/Frostbite-v5", "max_episode_frames": steps * 4,
                "sticky_actions": True}, "numerics": "fp32", "eval_slots": 16})


def frames_per_s(evaluator: Evaluator, episodes: int) -> tuple[float, list[float]]:
    genome = Genome(7).mutate(70, 0.005, "theta")
    seeds = [[300 + e for e in range(episodes)]]
    evaluator.prepare(episodes)
    result = evaluator.evaluate([genome], seeds)
    return result.frames / (result.wall_s - result.decode_s), result.returns[0]


def main() -> None:
    torch.set_num_threads(1)
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 500
    config = config_for(steps)
    evaluators = {"two lanes": TwoLanes(config), "one lane": OneLane(config)}
    rule = Evaluator(config)
    rows = []
    for episodes in EPISODES:
        rates: dict[str, list[float]] = {name: [] for name in evaluators}  # two, one
        returns = {}
        for _ in range(ROUNDS):
            for name, evaluator in evaluators.items():
                rate, returns[name] = frames_per_s(evaluator, episodes)
                rates[name].append(rate)
        assert returns["two lanes"] == returns["one lane"], "the lane split changed a result"
        ratios = [one / two for one, two in zip(rates["one lane"], rates["two lanes"],
                                                strict=True)]
        rows.append([episodes, str(evaluators["two lanes"].lane_sizes(episodes)),
                     str(evaluators["one lane"].lane_sizes(episodes)),
                     str(rule.lane_sizes(episodes)),
                     f"{statistics.median(rates['two lanes']):,.0f}",
                     f"{statistics.median(rates['one lane']):,.0f}",
                     f"**{statistics.median(ratios):.2f}×** "
                     f"({', '.join(f'{r:.2f}' for r in ratios)})", "yes"])
    for evaluator in evaluators.values():
        evaluator.close()
    body = table(["episodes in the job", "two lanes", "one lane", "the rule now",
                  "frames/s, two lanes", "frames/s, one lane", "one ÷ two (each round)",
                  "same returns"], rows)
    body += (f"\n\nOne Frostbite DNE genome (fp32, sticky actions, episodes capped at {steps} "
             f"agent steps), its episodes as one job, the two rules in turn {ROUNDS} times "
             "(medians); decoding excluded; 1 torch thread.")
    write_section("small-jobs", "Small Atari jobs: one lane or two", body)


if __name__ == "__main__":
    main()
