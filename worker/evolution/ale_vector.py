"""Atari through ALE's C++ vector env: the ``ale_vector`` backend (``env.backend``).

``ale_py.vector_env.AtariVectorEnv`` (ale-py >= 0.12.1) does what gymnasium's AtariPreprocessing
and FrameStackObservation do in Python (frame skip 4 with a max-pool of the last two frames,
84x84 grey by ``cv::INTER_AREA``, a 4-frame stack, up to ``noop_max`` no-op starts, sticky
actions and the episode's frame cap) in C++ threads, and ``send``/``recv`` release the GIL, so the
policies' forward of one pool runs while another pool emulates (``Evaluator`` alternates two).
Its defaults are those of an RL agent; ours are the Deep GA's: unclipped rewards, no FIRE on
reset, no end of episode on a life lost.

Every episode starts in its slot by a seeded *partial* reset (``reset_mask``), which gives the
same episode as a fresh env reset with that seed (a test pins it, and that slots and thread
counts change nothing), so an episode depends only on its seed and its actions. The vector env
steps every slot at once: a slot with no episode is sent NOOP and its output dropped; the next
episode there starts with a reset. ale-py draws no-op starts differently from gymnasium's
wrapper, so one seed gives another episode than the ``gymnasium`` backend.
"""

from __future__ import annotations

import numpy as np

from .config import EnvConfig
from .environments import (
    ATARI_FRAME_STACK,
    ATARI_SCREEN_SIZE,
    ATARI_STICKY_PROBABILITY,
    get_spec,
)

NOOP = 0


def vector_env(config: EnvConfig, size: int, threads: int = 1, rgb: bool = False):
    """An ``AtariVectorEnv`` of ``size`` slots as evaluation sees the game; ``rgb``: the same
    emulation seen as full-size colour screens, for a replay's video."""
    from ale_py.vector_env import AtariVectorEnv

    spec = get_spec(config.id)
    screen = {"img_height": 210, "img_width": 160, "grayscale": False, "stack_num": 1} if rgb \
        else {"img_height": ATARI_SCREEN_SIZE, "img_width": ATARI_SCREEN_SIZE,
              "grayscale": True, "stack_num": ATARI_FRAME_STACK}
    return AtariVectorEnv(
        spec.rom, size, num_threads=threads, frameskip=spec.frame_skip, maxpool=True,
        noop_max=config.noop_max, max_num_frames_per_episode=config.step_limit * spec.frame_skip,
        repeat_action_probability=ATARI_STICKY_PROBABILITY if config.sticky_actions else 0.0,
        full_action_space=False, episodic_life=False, reward_clipping=False,
        use_fire_reset=False, **screen)


class AlePool:
    """``size`` Atari slots in one ALE vector env; ``send`` returns at once, ``receive`` waits."""

    def __init__(self, config: EnvConfig, size: int, threads: int = 1,
                 rgb: bool = False) -> None:
        self.size = size
        self.env = vector_env(config, size, threads, rgb)
        # Partial resets need a full one first; these episodes are never played.
        self.env.reset(seed=np.arange(size, dtype=np.int64))
        self._actions = np.full(size, NOOP, dtype=np.int64)
        self._sent: np.ndarray | None = None

    def start(self, slot: int, seed: int) -> np.ndarray:
        return self.start_many(np.array([slot]), [seed])[0]

    def start_many(self, slots: np.ndarray, seeds: list[int]) -> np.ndarray:
        """One partial reset of ``slots``, each with its own seed; their first observations."""
        order = np.argsort(slots)  # the reset takes its seeds in slot order
        mask = np.zeros(self.size, dtype=bool)
        mask[slots] = True
        obs, info = self.env.reset(seed=np.asarray(seeds, dtype=np.int64)[order],
                                   options={"reset_mask": mask})
        where = np.empty(self.size, dtype=np.int64)
        where[info["env_id"]] = np.arange(len(info["env_id"]))
        return obs[where[slots]]

    def send(self, slots: np.ndarray, actions: np.ndarray) -> None:
        """Start a step of ``slots`` (the others get NOOP, their output is dropped)."""
        self._actions.fill(NOOP)
        self._actions[slots] = actions
        self._sent = slots
        self.env.send(self._actions)

    def receive(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sent slots' observations, rewards and done flags, in the order sent."""
        obs, rewards, terminated, truncated, info = self.env.recv()
        slots, self._sent = self._sent, None
        where = np.empty(self.size, dtype=np.int64)
        where[info["env_id"]] = np.arange(self.size)  # recv's order is the threads'
        rows = where[slots]
        return obs[rows], rewards[rows].astype(np.float64), (terminated | truncated)[rows]

    def step(self, slots: np.ndarray, actions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.send(slots, actions)
        return self.receive()

    def close(self) -> None:
        self.env.close()
