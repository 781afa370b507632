"""The config's ``env`` section: which environment the population is evaluated on, and how.

Its rules are the environment allowlist's (worker/evolution/environments.py): the id, the
options each env permits and their bounds, what only Atari has, and the backend's default.
"""

from __future__ import annotations

import math
from typing import Literal, Self

from pydantic import Field, field_validator, model_validator

from ..environments import ENVIRONMENTS, get_spec
from ..exceptions import UnknownEnvironmentError
from .base import Strict

DEFAULT_ENV_ID = "CartPole-v1"
EnvBackend = Literal["gymnasium", "ale_vector"]
# What a stored config lacking these fields meant (``run.upgrade_stored`` reads it so).
LEGACY_ENV = {"backend": "gymnasium"}


class EnvConfig(Strict):
    """Which environment the population is evaluated on, and how."""

    id: str = Field(
        DEFAULT_ENV_ID,
        description="Environment id; one of the engine's allowlist (GET /api/v1/environments).",
    )
    sticky_actions: bool = Field(
        False,
        description="Atari only: repeat the previous action with probability 0.25 (Machado et "
        "al.) instead of the deterministic emulator.",
    )
    noop_max: int = Field(
        30, ge=0, le=100,
        description="Atari only: at most this many no-op actions at the start of each episode.",
    )
    max_episode_frames: int | None = Field(
        None, ge=1, le=10_000_000,
        description="Cut episodes after this many environment frames (Such et al. used 20,000 "
        "on Atari). Unset: the environment's default cap where it has one (see its "
        "description; a new run stores it), else its own time limit.",
    )
    options: dict[str, bool | int | float] = Field(
        default_factory=dict,
        description="Extra keyword arguments of the environment that the allowlist permits "
        "(e.g. enable_wind for LunarLander).",
    )
    backend: EnvBackend | None = Field(
        None,
        description="What simulates the episodes. 'ale_vector': Atari only, ALE's C++ vector "
        "env (frame skip, max-pool, resize, frame stack, no-op starts and sticky actions in "
        "C++, about twice as fast); 'gymnasium': one gymnasium env per slot with its "
        "AtariPreprocessing wrapper, the only backend before this field existed. The two draw "
        "no-op starts differently, so one seed gives different episodes. Unset: 'ale_vector' "
        "for Atari, 'gymnasium' otherwise; a new run stores the value.",
        json_schema_extra={"unset": "auto"},
    )

    @property
    def step_limit(self) -> int:
        """Agent steps after which an episode is truncated: the env's time limit, or the
        cap when it is lower."""
        spec = get_spec(self.id)
        if self.max_episode_frames is None:
            return spec.max_episode_steps
        return min(spec.max_episode_steps, max(1, self.max_episode_frames // spec.frame_skip))

    @field_validator("id")
    @classmethod
    def _known_id(cls, value: str) -> str:
        if value not in ENVIRONMENTS:
            raise ValueError(str(UnknownEnvironmentError(value, list(ENVIRONMENTS))))
        return value

    @model_validator(mode="after")
    def _check_options(self) -> Self:
        spec = get_spec(self.id)
        for key, value in self.options.items():
            expected = spec.options.get(key)
            if expected is None:
                allowed = ", ".join(sorted(spec.options)) or "none"
                raise ValueError(f"options.{key}: not an option of {self.id} (allowed: {allowed})")
            if expected is float and isinstance(value, int) and not isinstance(value, bool):
                continue
            wrong_bool = expected is not bool and isinstance(value, bool)
            if not isinstance(value, expected) or wrong_bool:
                raise ValueError(f"options.{key}: must be a {expected.__name__}")
            low, high = spec.option_bounds.get(key, (-math.inf, math.inf))
            if not low <= value <= high:
                raise ValueError(f"options.{key}: must be between {low} and {high}")
        if not spec.is_atari and self.sticky_actions:
            raise ValueError("sticky_actions: only Atari environments have sticky actions")
        if self.backend == "ale_vector" and not spec.is_atari:
            raise ValueError("backend: 'ale_vector' simulates Atari games only; use "
                             "'gymnasium' or leave it unset")
        if self.backend == "ale_vector" and self.options:
            raise ValueError("backend: 'ale_vector' takes no env options")
        return self

    @property
    def resolved_backend(self) -> EnvBackend:
        """The backend as set, or the env's default when unset."""
        if self.backend is not None:
            return self.backend
        return "ale_vector" if get_spec(self.id).is_atari else "gymnasium"

