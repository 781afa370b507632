"""Does the factored forward (issue 32, ``hyper.forward``) move results? The same HNE run
played with ``materialised`` and with ``factored``, generation by generation: how many
fitnesses, elites and validation means are equal, and where they first differ.

The two forwards round differently in the last bits (worker/evolution/factored.py), so an
episode changes only where an action flips: an argmax of two nearly equal outputs, or a
continuous action. This counts what that did to whole runs, written into docs/RESULTS.md.

Usage: python bench/factored_same_results.py [generations] [preset ...]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
from concurrent.futures import ProcessPoolExecutor

from worker.evolution import loop
from worker.evolution.presets import get_preset
from worker.evolution.reports import GenerationReport

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

PRESETS = ("lunarlander-ga", "cartpole-quick")


def play(preset: str, forward: str, generations: int) -> list[dict]:
    config = get_preset(preset).config.with_overrides(
        {"encoding": "hyper", "hyper": {"forward": forward}, "max_generations": generations})
    return [r.model_dump(mode="json") for r in loop.run(config)
            if isinstance(r, GenerationReport)]


def compare(preset: str, generations: int) -> list[str]:
    with ProcessPoolExecutor(2) as pool:  # one core each
        materialised, factored = (pool.submit(play, preset, f, generations)
                                  for f in ("materialised", "factored"))
        a, b = materialised.result(), factored.result()
    individuals = sum(len(r["fitness"]) for r in a)
    same_fitness = sum(x == y for r, s in zip(a, b, strict=True)
                       for x, y in zip(r["fitness"], s["fitness"], strict=True))
    first = next((r["generation"] for r, s in zip(a, b, strict=True)
                  if (r["fitness"], r["elite"]) != (s["fitness"], s["elite"])), None)
    return [preset, str(generations), f"{individuals:,}", f"{same_fitness:,}",
            f"{sum(r['elite'] == s['elite'] for r, s in zip(a, b, strict=True))} of {len(a)}",
            "none" if first is None else str(first),
            f"{a[-1]['elite_validation_mean']:.1f} / {b[-1]['elite_validation_mean']:.1f}"]


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 8
    presets = sys.argv[2:] or PRESETS
    rows = [compare(preset, generations) for preset in presets]
    body = table(["preset (encoding hyper)", "generations", "individuals scored",
                  "same fitness", "same elite", "first generation that differs",
                  "last elite's validation mean, materialised / factored"], rows)
    body += ("\n\nThe same seed and config but `hyper.forward`, each played in a process of "
             "its own. Equal fitness: that episode's return was the same to the bit. It "
             "speaks for these presets and generations only (discrete actions; the ES and "
             "continuous-action presets are not measured here).")
    write_section("factored-same-results", "HNE's factored forward against the materialised "
                  "one: the same runs?", body, doc=RESULTS, header=RESULTS_HEADER)


if __name__ == "__main__":
    main()
