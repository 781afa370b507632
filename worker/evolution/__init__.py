"""The pure evolution engine: genomes as seed lists, the algorithms of the registry, policies,
environments and batched evaluation.

It does no I/O of its own — no database, web, Redis or queue — and returns reports for the
caller to store (a test enforces the imports). ``loop.run`` is the in-process driver.

Names are imported lazily, so that ``worker.evolution.config`` (what the API validates with)
can be used without loading torch or gymnasium.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "EnvConfig": "config", "PolicyConfig": "config", "RunConfig": "config",
    "HyperConfig": "config", "EvaluationResult": "evaluation", "Evaluator": "evaluation",
    "DeepGA": "ga", "EvaluationTask": "ask_tell", "Phase": "ask_tell",
    "PopulationState": "population", "RandomSearch": "random_search", "OpenAIES": "openai_es",
    "ALGORITHMS": "registry", "build_algorithm": "registry",
    "Genome": "genome", "Mutation": "genome", "PRESETS": "presets", "get_preset": "presets",
    "GenerationReport": "reports", "TestReport": "reports",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'worker.evolution' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
