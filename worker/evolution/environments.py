"""The allowlist of environments a run may name, as plain data.

This module imports nothing heavy (no gymnasium), so that the API can validate a config and list
the supported environments without loading simulators. ``envs.py`` builds the real environments.
A run can never name an arbitrary gymnasium id or import path: only the ids below exist.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

from .exceptions import UnknownEnvironmentError

Family = Literal["classic_control", "box2d", "atari"]

ATARI_FRAME_SKIP = 4
ATARI_SCREEN_SIZE = 84
ATARI_FRAME_STACK = 4
ATARI_STICKY_PROBABILITY = 0.25
ATARI_DEFAULT_MAX_FRAMES = 108_000  # ALE v5's own cap (30 minutes of play)


@dataclass(frozen=True)
class EnvSpec:
    """What the engine needs to know about one supported environment."""

    id: str
    family: Family
    observation_shape: tuple[int, ...]
    discrete: bool
    action_size: int  # number of actions (discrete) or action dimensions (continuous)
    action_low: float = -1.0
    action_high: float = 1.0
    max_episode_steps: int = 1000
    # A new run's cap (env.max_episode_frames) when it sets none: for envs where many policies
    # stand still until the time limit and spend most of a generation's frames doing so.
    default_episode_frames: int | None = None
    # Keyword arguments of gymnasium.make that a run may set, with their Python types.
    options: dict[str, type] = field(default_factory=dict)
    description: str = ""
    rom: str | None = None  # Atari: the ROM's name in ale_py (snake case), for its vector env
    # Anchors that put scores of different environments on one scale (backend/aggregates.py):
    # 0 = a random policy, 1 = the reference. Random: measured by bench/random_scores.py
    # (uniform actions, 100 seeded episodes) or, on Atari, rliable's table (Mnih et al. 2015).
    random_score: float | None = None
    # Atari: human (rliable's Atari table); otherwise gymnasium's solved threshold
    # (spec.reward_threshold). None where there is none (Pendulum): not normalised.
    reference_score: float | None = None

    @property
    def is_atari(self) -> bool:
        return self.family == "atari"

    @property
    def frame_skip(self) -> int:
        """Environment frames per agent step: what the frame budget counts."""
        return ATARI_FRAME_SKIP if self.is_atari else 1


def _atari(game: str, n_actions: int, description: str, random_score: float,
           human_score: float) -> EnvSpec:
    return EnvSpec(
        rom=re.sub(r"(?<!^)(?=[A-Z])", "_", game).lower(),  # MsPacman -> ms_pacman
        id=f"ALE/{game}-v5",
        family="atari",
        observation_shape=(ATARI_FRAME_STACK, ATARI_SCREEN_SIZE, ATARI_SCREEN_SIZE),
        discrete=True,
        action_size=n_actions,
        max_episode_steps=ATARI_DEFAULT_MAX_FRAMES // ATARI_FRAME_SKIP,
        description=description,
        random_score=random_score,
        reference_score=human_score,
    )


_LUNAR_OPTIONS = {"gravity": float, "enable_wind": bool, "wind_power": float,
                  "turbulence_power": float}

_SPECS: tuple[EnvSpec, ...] = (
    EnvSpec("CartPole-v1", "classic_control", (4,), True, 2, max_episode_steps=500,
            random_score=25.0, reference_score=475.0,
            description="Balance a pole on a cart; solved at a mean return of 475."),
    EnvSpec("Acrobot-v1", "classic_control", (6,), True, 3, max_episode_steps=500,
            random_score=-500.0, reference_score=-100.0,
            description="Swing a two-link arm above a line; returns from -500 up to about -60."),
    EnvSpec("MountainCar-v0", "classic_control", (2,), True, 3, max_episode_steps=200,
            random_score=-200.0, reference_score=-110.0,
            description="Drive an underpowered car up a hill; -200 means never reached."),
    EnvSpec("MountainCarContinuous-v0", "classic_control", (2,), False, 1,
            max_episode_steps=999, random_score=-33.3, reference_score=90.0,
            description="Mountain car with a continuous throttle."),
    EnvSpec("Pendulum-v1", "classic_control", (3,), False, 1, -2.0, 2.0, max_episode_steps=200,
            options={"g": float}, random_score=-1197.2,
            description="Swing up and hold a pendulum (torque in [-2, 2])."),
    EnvSpec("LunarLander-v3", "box2d", (8,), True, 4, max_episode_steps=1000,
            options=_LUNAR_OPTIONS, random_score=-191.0, reference_score=200.0,
            description="Land a module on a pad; solved at 200."),
    EnvSpec("LunarLanderContinuous-v3", "box2d", (8,), False, 2, max_episode_steps=1000,
            options=_LUNAR_OPTIONS, random_score=-206.7, reference_score=200.0,
            description="Lunar lander with continuous engines."),
    EnvSpec("BipedalWalker-v3", "box2d", (24,), False, 4, max_episode_steps=1600,
            options={"hardcore": bool}, default_episode_frames=1000,
            random_score=-89.5, reference_score=300.0,
            description="Walk a 2D biped forward; solved at 300. New runs cap episodes at "
            "1,000 frames unless env.max_episode_frames is set: at initialisation about 30% of "
            "policies stand still for the whole 1,600-step limit and use ~90% of the frames "
            "(set 1600 to let a walker finish the course)."),
    EnvSpec("BipedalWalkerHardcore-v3", "box2d", (24,), False, 4, max_episode_steps=2000,
            random_score=-107.3, reference_score=300.0,
            description="The biped with obstacles, stairs and pits."),
    _atari("Frostbite", 18, "Atari Frostbite, the paper's game; a random agent scores ~65.",
           65.2, 4334.7),
    _atari("Pong", 6, "Atari Pong; returns from -21 to 21.", -20.7, 14.6),
    _atari("Breakout", 4, "Atari Breakout.", 1.7, 30.5),
    _atari("SpaceInvaders", 6, "Atari Space Invaders.", 148.0, 1668.7),
    _atari("Qbert", 6, "Atari Q*bert.", 163.9, 13455.0),
    _atari("Seaquest", 18, "Atari Seaquest.", 68.4, 42054.7),
    _atari("MsPacman", 9, "Atari Ms. Pac-Man.", 307.3, 6951.6),
)

ENVIRONMENTS: dict[str, EnvSpec] = {spec.id: spec for spec in _SPECS}


def get_spec(env_id: str) -> EnvSpec:
    """The spec of an allowlisted id, or a clear error listing the supported ones."""
    try:
        return ENVIRONMENTS[env_id]
    except KeyError:
        raise UnknownEnvironmentError(env_id, list(ENVIRONMENTS)) from None
