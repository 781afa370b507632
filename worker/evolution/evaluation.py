"""Batched evaluation: many episodes of many different policies, stepped together.

The episodes of a chunk wait in a queue; up to ``eval_slots`` run at once. Each step is one
batched forward over all live slots (``PolicyBatch.act``) and one step of the env pool. A slot
whose episode ends takes the next queued episode, with that individual's weights copied into its
row; once the queue is empty, finished rows are compacted away so the forward shrinks with the
work. An episode's return depends only on its genome and its seed: evaluating a chunk twice, in
other chunk sizes or with other slot counts, gives the same numbers (tests pin this).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from .config import RunConfig
from .decoding import DEFAULT_CACHE_BYTES, Decoder, ParameterCache
from .encoding import build_encoding
from .environments import get_spec
from .envs import EnvPool, make_pool
from .exceptions import DeviceUnavailableError
from .genome import Genome
from .policies import PolicyBatch


@dataclass
class EvaluationResult:
    """Returns of every requested episode, grouped by genome, and what they cost."""

    returns: list[list[float]]
    frames: int
    steps: int
    wall_s: float
    decode_s: float = 0.0
    lengths: list[list[int]] = field(default_factory=list)

    @property
    def means(self) -> list[float]:
        return [float(np.mean(r)) for r in self.returns]

    @staticmethod
    def concat(parts: list[EvaluationResult]) -> EvaluationResult:
        return EvaluationResult(
            returns=[r for p in parts for r in p.returns],
            frames=sum(p.frames for p in parts),
            steps=sum(p.steps for p in parts),
            wall_s=sum(p.wall_s for p in parts),
            decode_s=sum(p.decode_s for p in parts),
            lengths=[n for p in parts for n in p.lengths],
        )


def resolve_device(name: str) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise DeviceUnavailableError("device: 'cuda' was asked for but no CUDA GPU is available")
    return torch.device(name)


class Evaluator:
    """Evaluates genomes of one run configuration; keeps its envs and decode cache warm."""

    def __init__(self, config: RunConfig, cache_bytes: int = DEFAULT_CACHE_BYTES,
                 vectorised_env: bool = True) -> None:
        self.config = config
        self.spec = get_spec(config.env.id)
        self.encoding = build_encoding(config)
        self.decoder = Decoder(self.encoding, ParameterCache(cache_bytes) if cache_bytes else None)
        self.device = resolve_device(config.device)
        self._vectorised = vectorised_env
        self._pools: dict[int, EnvPool] = {}

    @property
    def architecture(self):
        return self.encoding.architecture

    def _pool(self, size: int) -> EnvPool:
        pool = self._pools.get(size)
        if pool is None:
            pool = self._pools[size] = make_pool(self.config.env, size, self._vectorised)
        return pool

    def evaluate(self, genomes: list[Genome], seeds: list[list[int]]) -> EvaluationResult:
        """Run ``seeds[i]`` episodes of ``genomes[i]``; returns in the same order."""
        start = time.perf_counter()
        params = self.decoder.policy_params(genomes)
        decode_s = time.perf_counter() - start
        queue = [(g, e, seed) for g, row in enumerate(seeds) for e, seed in enumerate(row)]
        returns = [[0.0] * len(row) for row in seeds]
        lengths = [[0] * len(row) for row in seeds]
        if not queue:
            return EvaluationResult(returns, 0, 0, time.perf_counter() - start, decode_s, lengths)

        n_slots = min(self.config.eval_slots, len(queue))
        pool = self._pool(n_slots)
        policy = PolicyBatch(self.architecture, n_slots, self.device)
        # Row r of the policy batch runs episode row_episode[r] in env slot row_slot[r].
        row_slot = np.arange(n_slots)
        row_episode = np.empty(n_slots, dtype=np.int64)
        obs = np.zeros((n_slots, *self.spec.observation_shape),
                       dtype=np.uint8 if self.spec.is_atari else np.float32)
        next_episode = 0

        def begin(row: int) -> None:
            nonlocal next_episode
            g, _e, seed = queue[next_episode]
            row_episode[row] = next_episode
            next_episode += 1
            obs[row] = pool.start(int(row_slot[row]), seed)
            policy.set_row(row, params[g])

        for row in range(n_slots):
            begin(row)
        alive = np.ones(n_slots, dtype=bool)
        steps = 0
        while True:
            actions = policy.act(obs)
            live = np.flatnonzero(alive)
            new_obs, rewards, dones = pool.step(row_slot[live], actions[live])
            obs[live] = new_obs
            steps += len(live)
            for i, row in enumerate(live):
                g, e, _seed = queue[row_episode[row]]
                returns[g][e] += float(rewards[i])
                lengths[g][e] += 1
                if dones[i]:
                    if next_episode < len(queue):
                        begin(row)
                    else:
                        alive[row] = False
            n_alive = int(alive.sum())
            if n_alive == 0:
                break
            if next_episode == len(queue) and n_alive <= len(alive) // 2:
                keep = np.flatnonzero(alive)
                policy.keep_rows(keep)
                row_slot, row_episode, obs = row_slot[keep], row_episode[keep], obs[keep]
                alive = np.ones(len(keep), dtype=bool)
        frames = steps * self.spec.frame_skip
        return EvaluationResult(returns, frames, steps, time.perf_counter() - start, decode_s,
                                lengths)

    def close(self) -> None:
        for pool in self._pools.values():
            pool.close()
        self._pools.clear()
