"""One episode of one genome, played in an environment that renders: the frames of a replay.

The episode is the same one evaluation plays for that seed (the same env, wrappers and reset,
one policy row): its return equals the recorded one, which the replay test pins. Frames are
the environment's own ``rgb_array`` renders, thinned to at most ``max_frames`` so that a long
Atari episode still makes a small video.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .envs import make_env
from .evaluation import Evaluator
from .genome import Genome
from .policies import PolicyBatch

DEFAULT_MAX_FRAMES = 300


@dataclass
class Recording:
    """An episode's return, its length in agent steps, and every ``stride``-th rendered frame."""

    episode_return: float
    length: int
    frames: list[np.ndarray]
    stride: int


def record_episode(evaluator: Evaluator, genome: Genome, seed: int,
                   max_frames: int = DEFAULT_MAX_FRAMES) -> Recording:
    """Play ``genome`` on episode ``seed`` and keep its frames (at most ``max_frames``)."""
    params = evaluator.decoder.policy_params([genome])[0]
    policy = PolicyBatch(evaluator.architecture, 1, evaluator.device)
    policy.set_row(0, params)
    env = make_env(evaluator.config.env, render_mode="rgb_array")
    try:
        obs, _ = env.reset(seed=seed)
        frames = [np.asarray(env.render())]
        total, length, done, stride = 0.0, 0, False, 1
        while not done:
            action = policy.act(np.asarray(obs)[None])[0]
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            length += 1
            done = terminated or truncated
            if length % stride == 0:
                frames.append(np.asarray(env.render()))
                if len(frames) > max_frames:  # thin as we go: memory stays bounded
                    frames, stride = frames[::2], stride * 2
    finally:
        env.close()
    return Recording(total, length, frames, stride)
