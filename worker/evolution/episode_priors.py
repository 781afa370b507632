"""Measured episode lengths of generation 0 per environment (episode_priors.json, written by
bench/episode_priors.py): what the unset C and E and the cost estimate go by before a run has
played anything. Torch-free and config-free, so that both can import it."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

PRIORS = Path(__file__).with_name("episode_priors.json")


@cache
def _priors() -> dict[str, dict[str, Any]]:
    return json.loads(PRIORS.read_text())["envs"]


def prior(env_id: str) -> dict[str, Any] | None:
    """The env's measured frames per training and per validation episode, if measured."""
    return _priors().get(env_id)


def length_ratio(env_id: str) -> float:
    """A training episode's frames ÷ an elite candidate's validation episode's (1 if the env
    was not measured): CartPole's candidates play ~6x longer than the average individual."""
    found = prior(env_id)
    if found is None or not found["validation_episode_frames"]:
        return 1.0
    return found["train_episode_frames"] / found["validation_episode_frames"]
