"""A run's algorithm, built from the registry's entry for ``RunConfig.algorithm``.

It sits above the algorithms' interface (ask_tell) and below the drivers (loop.py, the worker's
phases, ``hne evolve --resume``), apart from the registry: the registry is data that the config
validates names against, and this is what loads an algorithm's module (``AlgorithmSpec.factory``,
"module:Class"), only when one is built, so that neither the config nor the API loads torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .registry import ALGORITHMS

if TYPE_CHECKING:
    from .ask_tell import Algorithm
    from .checkpoints import Checkpoints
    from .config import RunConfig
    from .encoding import Encoding


def build_algorithm(config: RunConfig, encoding: Encoding | None = None,
                    checkpoints: Checkpoints | None = None) -> Algorithm:
    """The config's algorithm. ``checkpoints`` holds the dense vectors of an algorithm that
    has them (OpenAI-ES's mean); the others ignore it."""
    spec = ALGORITHMS[config.algorithm]
    module, name = spec.factory.split(":")
    cls = getattr(importlib.import_module(f".{module}", __package__), name)
    return cls(config, encoding, checkpoints)
