"""What ``hyper.mutation_scale: policy`` costs: deriving one lineage's sigmas (its probe
mutations generated through H, ``worker/evolution/mutation_scale.py``) against decoding and
generating one child's policy, the unit a generation is made of, on the LunarLander MLP and the
Nature-DQN. A worker process memoises what it derived (``hne worker`` does not fork per job), and
a GA's lineages only die out, so a run derives at most T lineages' sigmas per worker process
(the parents of generation 1), once: the table gives that one-off cost at the studies' T.

Usage: python bench/bench_mutation_scale.py
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import itertools
import time

import torch

from worker.evolution import mutation_scale
from worker.evolution.config import RunConfig
from worker.evolution.decoding import Decoder, ParameterCache
from worker.evolution.encoding import build_encoding
from worker.evolution.genome import Genome

from _markdown import table, write_section

REPEATS = 7
# (name, config, N, T): the settings of docs/RESULTS.md's LunarLander and Frostbite 2M studies.
CASES = [
    ("LunarLander-v3 MLP (z 4 → 8 → 32)", {"env": {"id": "LunarLander-v3"}, "sigma": 0.02},
     128, 20),
    ("Frostbite Nature-DQN (z 32 → 128 → 128 → 256)", {"env": {"id": "ALE/Frostbite-v5"},
                                                      "sigma": 0.005}, 32, 8),
]


def median_s(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def measure(config: RunConfig) -> tuple[float, float]:
    """(seconds to derive one fresh lineage's sigmas, seconds to decode and generate a child)."""
    encoding = build_encoding(config)
    fresh = itertools.count(1)

    def derive() -> None:
        mutation_scale._cache.clear()
        mutation_scale.policy_sigmas(encoding, next(fresh), config.sigma)

    decoder = Decoder(encoding, ParameterCache(1 << 30))
    parent = Genome(3).mutate(7, config.sigma, "H")
    decoder.policy_params([parent])
    children = itertools.count(100)

    def child() -> None:
        n = next(children)
        decoder.policy_params([parent.mutate(n, config.sigma, "z" if n % 2 else "H")])

    return median_s(derive), median_s(child, REPEATS * 3)


def main() -> None:
    torch.set_num_threads(1)
    rows = []
    for name, overrides, n, t in CASES:
        config = RunConfig.model_validate({**overrides, "encoding": "hyper"})
        derive, child = measure(config)
        rows.append([name, f"{derive * 1e3:,.1f}", f"{child * 1e3:,.2f}",
                     f"{derive / child:,.1f}×", f"N = {n}, T = {t}", f"{t * derive:,.1f}"])
    write_section("mutation-scale", "Deriving a lineage's sigmas (hyper.mutation_scale: policy)",
                  "One torch thread, medians of repeated calls.\n\n"
                  + table(["policy", "derive one lineage (ms)", "decode + generate one child "
                           "(ms)", "derive ÷ child", "study settings",
                           "T lineages, once per worker process (s)"], rows)
                  + "\n\nThe generation-0 probe derives 4 lineages more (its mutated "
                  "parents). Against a run: the Frostbite 2M study's runs took hours, its "
                  "LunarLander runs about a minute of two workers each.")


if __name__ == "__main__":
    main()
