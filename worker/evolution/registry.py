"""The algorithms a run can use, by the name its config stores (``RunConfig.algorithm``).

Everything that offers a choice of algorithm learns it here: the config's schema (and so the
API's ``/schema/config`` and the dashboard's form), the API's filters, the contracts the
dashboard reads, the queue's adapter, ``hne evolve --resume`` and the run files. None of them
names an algorithm's class or state. Adding an algorithm is one engine module with ask/tell
(``ask_tell.Algorithm``) and one entry below, plus its tests and presets.

It is data and imports nothing of the engine, so that the config (which validates names
against it) sits below the algorithms: ``algorithms.build_algorithm`` builds one from its
``factory``, loading the algorithm's module then. Torch-free (the API imports it).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AlgorithmSpec:
    name: str
    title: str = ""
    description: str = ""
    factory: str = ""  # "module:Class" under worker.evolution
    # Its population is pairs of mirrored perturbations (N must be even).
    mirrored: bool = False
    # Each generation validates one genome, its mean, not the top C (C is 1).
    validates_mean: bool = False
    label: str = ""  # short, for method names on the compare page: "GA", "ES"
    section: str | None = None  # its own config section ("es"), read by no other algorithm
    unused: tuple[str, ...] = ()  # config fields (dotted) it ignores: the form hides them


ALGORITHMS: dict[str, AlgorithmSpec] = {spec.name: spec for spec in (
    AlgorithmSpec("ga", "Deep GA", "the Deep GA of Such et al. (truncation selection, one "
                  "elite)", "ga:DeepGA", label="GA"),
    AlgorithmSpec("rs", "Random search", "random search, N fresh genomes every generation "
                  "(the paper's baseline)", "random_search:RandomSearch", label="RS",
                  unused=("truncation", "sigma", "hyper.z_mutation_prob", "hyper.sigma_h",
                          "hyper.sigma_z", "hyper.mutation_scale")),
    AlgorithmSpec("es", "OpenAI-ES", "OpenAI's evolution strategy of Salimans et al. (mirrored "
                  "noise around one mean, centred ranks, Adam); with encoding 'hyper' the noise "
                  "is over the hypernetwork genome (Hyper-ES)", "openai_es:OpenAIES",
                  mirrored=True, validates_mean=True, label="ES", section="es",
                  unused=("truncation", "sigma", "elite_candidates", "hyper.z_mutation_prob",
                          "hyper.sigma_h", "hyper.sigma_z")),
)}
ALGORITHM_NAMES: tuple[str, ...] = tuple(ALGORITHMS)
# How a genome becomes the policy's weights (encoding.py); every algorithm takes either.
ENCODINGS: tuple[str, ...] = ("direct", "hyper")


def method_label(algorithm: str, encoding: str) -> str:
    """A run's method as the compare page groups it: GA-DNE, GA-HNE, ES-DNE, ES-HNE, and RS
    (random search over direct genomes, the paper's baseline; RS-HNE over hypernetworks)."""
    spec = ALGORITHMS.get(algorithm)
    label = spec.label if spec is not None and spec.label else algorithm.upper()
    encoded = "HNE" if encoding == "hyper" else "DNE"
    return label if label == "RS" and encoded == "DNE" else f"{label}-{encoded}"


def describe() -> str:
    """The config field's description: every algorithm, one clause each."""
    return "; ".join(f"'{s.name}': {s.description}" for s in ALGORITHMS.values()) + "."

