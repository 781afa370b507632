"""How far one mutation moves a policy, by encoding and sigma rule: the measurement behind
``hyper.mutation_scale`` (issue #30), written into docs/RESULTS.md.

For the LunarLander MLP (the studies' sigma 0.02) and the Frostbite Nature-DQN (the paper's
0.005), DNE and HNE (the default linear form, auto sizing) under both rules: each run seed's
generation-0 probe (worker/evolution/init_diagnostics.py ``mutation_steps``, what every run
stores and its page shows: real children decoded as a worker decodes them) gives the median
over layers of ``||dW|| / ||W||`` for a DNE-equivalent mutation and for an H- and a
z-mutation. The table is the median and range over the seeds of each kind's step ÷ DNE's.

Usage: python bench/mutation_steps.py [seeds]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import statistics
import sys

import torch

from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator
from worker.evolution.init_diagnostics import mutation_steps

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

POLICIES = [("LunarLander-v3, 8-64-64-4 MLP", {"env": {"id": "LunarLander-v3"}, "sigma": 0.02}),
            ("Frostbite, Nature-DQN", {"env": {"id": "ALE/Frostbite-v5"}, "sigma": 0.005})]
ARMS = [("DNE", {"encoding": "direct"}),
        ("HNE, absolute (one sigma on H and z)",
         {"encoding": "hyper", "hyper": {"mutation_scale": "absolute"}}),
        ("HNE, policy (the new default)",
         {"encoding": "hyper", "hyper": {"mutation_scale": "policy"}})]


def _range(values: list[float], percent: bool = False) -> str:
    fmt = (lambda v: f"{v:.1%}") if percent else (lambda v: f"{v:.2f}×")
    return f"{fmt(statistics.median(values))} ({fmt(min(values))}–{fmt(max(values))})"


def main() -> None:
    torch.set_num_threads(1)
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    rows = []
    for policy, base in POLICIES:
        for arm, overrides in ARMS:
            dne, ratios, sigmas = [], {}, {}
            for seed in range(seeds):
                config = RunConfig.model_validate({**base, **overrides, "seed": seed,
                                                   "population_size": 8, "truncation": 4})
                population = build_algorithm(config).init().population
                steps = mutation_steps(Evaluator(config, vectorised_env=False), population,
                                       seed)
                dne.append(steps.median["dne"])
                for target, ratio in steps.ratio.items():
                    ratios.setdefault(target, []).append(ratio)
                    sigmas.setdefault(target, []).append(steps.sigmas[target])
            rows.append([policy, arm, _range(dne, percent=True),
                         *(_range(ratios[t]) if t in ratios else "–" for t in ("H", "z")),
                         ", ".join(f"{t} {statistics.median(v):.4g}"
                                   for t, v in sigmas.items()) or "–"])
    write_section(
        "mutation-steps", "How far one mutation moves the policy, by encoding and sigma rule",
        f"Medians over {seeds} run seeds (range in brackets) of each run's generation-0 probe: "
        "4 parents, each mutated once per kind, decoded as a worker decodes them. "
        "DNE-equivalent: the median over layers of ||dW|| / ||W|| when sigma × N(0, I) is "
        "added to the policy's weights; H and z: an H- or z-mutation's median step ÷ that. "
        "The run warns outside 0.5–2×.\n\n"
        + table(["policy", "encoding, sigma rule", "DNE-equivalent step", "H step ÷ DNE",
                 "z step ÷ DNE", "sigma used (median)"], rows)
        + "\n\nWith one sigma for both encodings (every HNE run before `hyper.mutation_scale`) "
        "a z-mutation moves the policy a small fraction of a DNE mutation's step, and on the "
        "MLP an H-mutation about half: half of HNE's mutations (z_mutation_prob 0.5) "
        "explored far less than DNE's at the same sigma. The rule matches the median over "
        "layers, not every layer: H is shared by all layers and the auto scale gives every "
        "generated layer the same relative step, while DNE's step is sigma ÷ the layer's "
        "init std, larger for wide-input layers (the run page shows each layer).",
        doc=RESULTS, header=RESULTS_HEADER)


if __name__ == "__main__":
    main()
