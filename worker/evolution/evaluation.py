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
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from . import weight_stats
from .config import RunConfig
from .decoding import DEFAULT_CACHE_BYTES, Decoder, ParameterCache
from .encoding import build_encoding
from .environments import get_spec
from .envs import EnvPool, make_pool
from .exceptions import DeviceUnavailableError, EvaluationInterrupted
from .genome import Genome
from .policies import PolicyBatch

STOP_CHECK_S = 0.5  # how often a running evaluation asks its caller whether to stop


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

    def evaluate(self, genomes: list[Genome], seeds: list[list[int]],
                 should_stop: Callable[[], bool] | None = None) -> EvaluationResult:
        """Run ``seeds[i]`` episodes of ``genomes[i]``; returns in the same order.

        ``should_stop`` is asked about every ``STOP_CHECK_S`` seconds of stepping; when it
        answers True the evaluation raises ``EvaluationInterrupted`` (a cancelled run's chunk
        must not hold its worker for the rest of a long Atari chunk)."""
        start = time.perf_counter()
        params = self.decoder.policy_params(genomes)
        decode_s = time.perf_counter() - start
        # The episode queue, flattened genome by genome: episode q belongs to genome q_genome[q].
        q_genome = np.repeat(np.arange(len(seeds)), [len(row) for row in seeds])
        q_seed = [seed for row in seeds for seed in row]
        n_queue = len(q_seed)
        ep_return = np.zeros(n_queue, dtype=np.float64)
        ep_length = np.zeros(n_queue, dtype=np.int64)
        if n_queue:
            self._run_queue(params, q_genome, q_seed, ep_return, ep_length, should_stop)
        returns = [[] for _ in seeds]
        lengths = [[] for _ in seeds]
        for q in range(n_queue):
            returns[q_genome[q]].append(float(ep_return[q]))
            lengths[q_genome[q]].append(int(ep_length[q]))
        steps = int(ep_length.sum())
        return EvaluationResult(returns, steps * self.spec.frame_skip, steps,
                                time.perf_counter() - start, decode_s, lengths)

    def _run_queue(self, params: torch.Tensor, q_genome: np.ndarray, q_seed: list[int],
                   ep_return: np.ndarray, ep_length: np.ndarray,
                   should_stop: Callable[[], bool] | None = None) -> None:
        """Run every queued episode to its end; accumulate returns and lengths in place."""
        next_check = time.monotonic() + STOP_CHECK_S
        n_queue = len(q_seed)
        n_slots = min(self.config.eval_slots, n_queue)
        pool = self._pool(n_slots)
        policy = PolicyBatch(self.architecture, n_slots, self.device)
        # Row r of the policy batch runs queued episode row_episode[r] in env slot row_slot[r].
        row_slot = np.arange(n_slots)
        row_episode = np.arange(n_slots)
        obs = np.zeros((n_slots, *self.spec.observation_shape),
                       dtype=np.uint8 if self.spec.is_atari else np.float32)
        for row in range(n_slots):
            obs[row] = pool.start(row, q_seed[row])
            policy.set_row(row, params[q_genome[row]])
        next_episode = n_slots
        alive = np.ones(n_slots, dtype=bool)
        live = np.arange(n_slots)  # rows whose episode still runs; dead rows wait to be compacted
        while True:
            if should_stop is not None and time.monotonic() >= next_check:
                if should_stop():
                    raise EvaluationInterrupted("the caller asked the evaluation to stop")
                next_check = time.monotonic() + STOP_CHECK_S
            actions = policy.act(obs)
            all_live = len(live) == len(alive)
            new_obs, rewards, dones = pool.step(row_slot if all_live else row_slot[live],
                                                actions if all_live else actions[live])
            episodes = row_episode if all_live else row_episode[live]
            if all_live:
                obs[:] = new_obs
            else:
                obs[live] = new_obs
            ep_return[episodes] += rewards
            ep_length[episodes] += 1
            if not dones.any():
                continue
            finished = live[dones]
            refill = finished[: max(0, n_queue - next_episode)]
            for row in refill:
                row_episode[row] = next_episode
                obs[row] = pool.start(int(row_slot[row]), q_seed[next_episode])
                policy.set_row(int(row), params[q_genome[next_episode]])
                next_episode += 1
            if len(refill) == len(finished):
                continue
            alive[finished[len(refill):]] = False  # the queue is empty: these rows are done
            live = np.flatnonzero(alive)
            if len(live) == 0:
                return
            if len(live) <= len(alive) // 2:  # compact, so the forward shrinks with the work
                policy.keep_rows(live)
                row_slot, row_episode, obs = row_slot[live], row_episode[live], obs[live]
                alive = np.ones(len(live), dtype=bool)
                live = np.arange(len(live))

    def diagnostics(self, genome: Genome, with_direct_init: bool = False) -> dict:
        """Weight statistics and layer scales of one genome, for its generation report."""
        vector = self.decoder.decode(genome)
        scales = self.decoder.scales(genome)
        params = self.encoding.policy_params(vector.unsqueeze(0), scales.unsqueeze(0))[0]
        arch = self.architecture
        out = {
            "layer_scales": dict(zip(self.encoding.scale_names, scales.tolist(), strict=True)),
            "weight_stats": weight_stats.policy_stats(params, arch),
            "genome_stats": weight_stats.genome_stats(vector, self.encoding),
        }
        if with_direct_init:
            out["direct_init_stats"] = weight_stats.direct_init_stats(arch, genome.init_seed)
        return out

    def close(self) -> None:
        for pool in self._pools.values():
            pool.close()
        self._pools.clear()
