"""What the config says about the algorithm: the names it may choose (the registry's, so that
adding an algorithm is a registry entry, not a config change), the ``es`` section that only
OpenAI-ES reads, and the rules between the algorithm and the population it selects from.

The registry is data: validating a name never imports an algorithm (nor torch).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..registry import ALGORITHM_NAMES, ALGORITHMS, ENCODINGS
from .base import Strict

AlgorithmName = Literal[ALGORITHM_NAMES]  # type: ignore[valid-type]
EncodingName = Literal[ENCODINGS]  # type: ignore[valid-type]


class ESConfig(Strict):
    """OpenAI-ES (Salimans et al. 2017, openai/evolution-strategies-starter): the settings of
    algorithm 'es'; the Deep GA and random search ignore them. Defaults: the paper's MuJoCo and
    Atari settings (noise 0.02, Adam 0.01, L2 0.005)."""

    sigma: float = Field(
        0.02, gt=0.0, le=10.0,
        description="Noise std: each perturbation is the mean plus and minus sigma x N(0, I) "
        "(mirrored sampling), over every part of the genome (H and z under HNE).")
    learning_rate: float = Field(
        0.01, gt=0.0, le=10.0, description="Adam's step size on the estimated gradient.")
    weight_decay: float = Field(
        0.005, ge=0.0, le=1.0,
        description="L2 coefficient: weight_decay x mean is added to the (negated) gradient "
        "estimate before Adam, as in OpenAI's code; 0 turns it off.")
    beta1: float = Field(0.9, ge=0.0, lt=1.0, description="Adam's first-moment decay.")
    beta2: float = Field(0.999, ge=0.0, lt=1.0, description="Adam's second-moment decay.")
    epsilon: float = Field(1e-8, gt=0.0, le=1.0,
                           description="Adam's epsilon, added to the root of the second moment.")


def check_selection(algorithm: str, population_size: int, truncation: int,
                    elite_candidates: int | None) -> None:
    """Refuses a population the algorithm cannot select from: the top T and C within N, and
    mirrored pairs (ES) filling it (a ValueError that names the field)."""
    if truncation > population_size:
        raise ValueError("truncation: must not exceed population_size")
    if (elite_candidates or 0) > population_size:
        raise ValueError("elite_candidates: must not exceed population_size")
    if ALGORITHMS[algorithm].mirrored and population_size % 2:
        raise ValueError(f"population_size: {algorithm} samples mirrored pairs, so "
                         "it must be even")
