"""The pure evolution engine: genomes as seed lists, the algorithms of the registry, policies,
environments and batched evaluation.

It does no I/O of its own — no database, web, Redis or queue — and returns reports for the
caller to store (a test enforces the imports). ``loop.run`` is the in-process driver.

Names are imported lazily, so that ``worker.evolution.config`` (what the API validates with)
can be used without loading torch or gymnasium.

Its modules stand in layers, from the ground up: a module imports only modules of its own
layer or a lower one, at its top, in a function or for annotations alike, so that it can be
read after what it builds on and none of them imports back (tests/evolution/
test_engine_imports.py reads this list and checks every import against it; a new module joins
a layer here):

1. ground, plain names and numbers: exceptions, atari_games, episode_priors, identity,
   seeding, selection, genome, lineage, observation_norm, reports, checkpoints
2. what a run may choose, and the config that validates it (torch-free data): environments,
   registry, config (the package, its modules with it)
3. what a config implies without torch: architecture, hyper_layout, sizes, cost, presets,
   elite_file, episode_seeds
4. networks and environments: factored, policies, minatar_env, ale_vector, envs
5. encodings, genomes to weights: hyper, encoding, decoding, mutation_scale, weight_stats,
   export
6. evaluation, policies playing episodes: lanes, evaluation, recording, init_diagnostics
7. the algorithms, behind their ask/tell interface: ask_tell, population, ga, random_search,
   openai_es
8. drivers, an algorithm built by name and run: algorithms, loop, __init__
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "EnvConfig": "config", "PolicyConfig": "config", "RunConfig": "config",
    "HyperConfig": "config", "EvaluationResult": "evaluation", "Evaluator": "evaluation",
    "DeepGA": "ga", "EvaluationTask": "ask_tell", "Phase": "ask_tell",
    "PopulationState": "population", "RandomSearch": "random_search", "OpenAIES": "openai_es",
    "ALGORITHMS": "registry", "build_algorithm": "algorithms",
    "Genome": "genome", "Mutation": "genome", "PRESETS": "presets", "get_preset": "presets",
    "GenerationReport": "reports", "TestReport": "reports",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'worker.evolution' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
