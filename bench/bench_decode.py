"""Decoding a child from a cached parent vs one ``randn`` of the policy's size (Nature-DQN),
for the direct encoding and for HNE (where the policy is generated through the hypernetwork).

Usage: python bench/bench_decode.py
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import time

import torch

from worker.evolution.config import RunConfig
from worker.evolution.decoding import Decoder, ParameterCache
from worker.evolution.encoding import build_encoding
from worker.evolution.genome import Genome

from _markdown import table, write_section

REPEATS = 30
GOAL = 1.5


def median_ms(fn, repeats: int = REPEATS) -> float:
    """Median wall time; every call allocates its output, as decoding does."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2] * 1e3


def hne_child(config: RunConfig, children) -> tuple[float, float, int]:
    """Median time to decode an HNE child and generate its 1.69M policy weights."""
    hyper = config.with_overrides({"encoding": "hyper"})
    encoding = build_encoding(hyper)
    decoder = Decoder(encoding, ParameterCache(1 << 30))
    parent = Genome(3)
    for i in range(99):
        parent = parent.mutate(20_000 + i, 0.005, "z" if i % 2 else "H")
    decoder.policy_params([parent])

    def one() -> None:
        n = next(children)
        decoder.policy_params([parent.mutate(n, 0.005, "z" if n % 2 else "H")])

    ratio = encoding.architecture.num_params / encoding.genome_size
    return median_ms(one), ratio, encoding.genome_size


def main() -> None:
    torch.set_num_threads(1)
    config = RunConfig.model_validate({"env": {"id": "ALE/Frostbite-v5"}})
    encoding = build_encoding(config)
    size = encoding.genome_size
    generator = torch.Generator()
    parent = Genome(7)
    for i in range(99):
        parent = parent.mutate(10_000 + i, 0.005, "theta")
    cache_entries = 50
    cached = Decoder(encoding, ParameterCache(cache_entries * size * 4))
    cached.decode(parent)
    kept: list[torch.Tensor] = []  # randn's outputs stay alive as the cache's do

    def one_randn() -> None:
        kept.append(torch.randn(size, generator=generator.manual_seed(1)))
        del kept[:-cache_entries]

    children = iter(range(10**6))

    def one_child() -> None:
        cached.decode(parent.mutate(next(children), 0.005, "theta"))

    # Interleaved, so that both see the same state of a shared, noisy machine.
    randn_times, child_times = [], []
    for _ in range(REPEATS):
        randn_times.append(median_ms(one_randn, repeats=1))
        child_times.append(median_ms(one_child, repeats=1))
    randn = sorted(randn_times)[REPEATS // 2]
    child_ms = sorted(child_times)[REPEATS // 2]
    naive = Decoder(encoding, None)
    replay_ms = median_ms(lambda: naive.decode(parent.mutate(1, 0.005, "theta")), repeats=3)

    rows = [
        ["one `torch.randn` of the policy's size", f"{randn:.2f}", "1.00×", ""],
        ["child of a cached parent (one randn, one multiply, one add)", f"{child_ms:.2f}",
         f"**{child_ms / randn:.2f}×**", f"≤ {GOAL}× " + ("met" if child_ms / randn <= GOAL
                                                          else "not met")],
        ["naive replay of a 100-mutation genome (no cache)", f"{replay_ms:.1f}",
         f"{replay_ms / randn:.0f}×", ""],
    ]
    hne_child_ms, hne_ratio, hne_genome = hne_child(config, children)
    rows += [
        ["HNE: child of a cached parent, policy generated through H (z or H mutated)",
         f"{hne_child_ms:.2f}", f"**{hne_child_ms / randn:.2f}×**", "measured, no goal"],
        [f"HNE genome: {hne_genome:,} parameters for the {size:,} of the policy",
         "", f"**{hne_ratio:.1f}× smaller**", "≥ 5× " + ("met" if hne_ratio >= 5 else "not met")],
    ]
    body = table(["operation", "median ms", "÷ randn", "goal"], rows)
    body += (f"\n\nNature-DQN, {size:,} parameters, float32, 1 torch thread, median of {REPEATS}.")
    write_section("decode", "Decoding a seed-list genome (1.69M parameters)", body)


if __name__ == "__main__":
    main()
