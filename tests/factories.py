"""Factories for engine objects: a test names only what it cares about."""

from __future__ import annotations

from typing import Any

from worker.evolution.config import RunConfig
from worker.evolution.genome import Genome
from worker.evolution.presets import get_preset


def make_config(**overrides: Any) -> RunConfig:
    """The quick CartPole config with a small budget, plus ``overrides`` (nested dicts merge)."""
    base = get_preset("cartpole-quick").config.with_overrides(
        {"population_size": 16, "truncation": 4, "elite_candidates": 4,
         "validation_episodes": 5, "max_generations": 3})
    return base.with_overrides(overrides)


def make_atari_config(**overrides: Any) -> RunConfig:
    """Frostbite with the Nature-DQN net, a handful of individuals and short episodes."""
    return RunConfig.model_validate({
        "env": {"id": "ALE/Frostbite-v5", "max_episode_frames": 1200},
        "population_size": 3, "truncation": 2, "elite_candidates": 2,
        "validation_episodes": 1, "max_generations": 2, "sigma": 0.005, "eval_slots": 3,
    }).with_overrides(overrides)


def make_genome(init_seed: int = 1, mutations: int = 0, sigma: float = 0.05,
                target: str = "theta") -> Genome:
    """A genome with ``mutations`` mutations of seeds 100, 101, ..."""
    genome = Genome(init_seed)
    for i in range(mutations):
        genome = genome.mutate(100 + i, sigma, target)
    return genome
