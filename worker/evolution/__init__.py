"""The pure evolution engine: genomes as seed lists, the Deep GA and random search, policies,
environments and batched evaluation.

It does no I/O of its own — no database, web, Redis or queue — and returns reports for the
caller to store (a test enforces the imports). ``loop.run`` is the in-process driver.
"""

from .config import EnvConfig, PolicyConfig, RunConfig
from .evaluation import EvaluationResult, Evaluator
from .ga import DeepGA, EvaluationTask, GAState, Phase
from .genome import Genome, Mutation
from .presets import PRESETS, get_preset
from .reports import GenerationReport, TestReport

__all__ = [
    "PRESETS",
    "DeepGA",
    "EnvConfig",
    "EvaluationResult",
    "EvaluationTask",
    "Evaluator",
    "GAState",
    "GenerationReport",
    "Genome",
    "Mutation",
    "Phase",
    "PolicyConfig",
    "RunConfig",
    "TestReport",
    "get_preset",
]
