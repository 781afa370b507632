"""Seed derivation: every random draw of a run comes from its seed and its coordinates.

A seed is a pure function of ``(run_seed, purpose, *coordinates)``, computed with BLAKE2b, so a
retried job, another worker or another machine draws exactly the same numbers, and the seed of
one individual's episode does not depend on which other individuals share its chunk.
"""

from __future__ import annotations

import hashlib

SEED_BITS = 63
ENV_SEED_BITS = 31  # ALE and some gymnasium envs take a signed 32-bit seed

PURPOSE_INIT = "init"
PURPOSE_MUTATION = "mutation"
PURPOSE_PARENT = "parent"
PURPOSE_TRAIN_EPISODE = "train-episode"
PURPOSE_VALIDATION_EPISODE = "validation-episode"
PURPOSE_TEST_EPISODE = "test-episode"
PURPOSE_ELITE_TEST = "elite-test"  # a test of any generation's elite (episode_seeds.py)
PURPOSE_HYPER_TARGET = "hyper-target"
PURPOSE_DIAGNOSTICS = "diagnostics"  # the observations generation 0 is probed on
PURPOSE_ES_NOISE = "es-noise"  # a mirrored pair's perturbation, per part of the genome
PURPOSE_ES_EPISODE = "es-episode"  # the episodes both members of a pair are scored on


def derive_seed(run_seed: int, purpose: str, *coordinates: int, bits: int = SEED_BITS) -> int:
    """A non-negative integer of ``bits`` bits, unique to the run seed, purpose and coordinates."""
    text = ":".join([purpose, str(run_seed), *(str(int(c)) for c in coordinates)])
    digest = hashlib.blake2b(text.encode("ascii"), digest_size=8).digest()
    return int.from_bytes(digest, "little") & ((1 << bits) - 1)


def env_seed(run_seed: int, purpose: str, *coordinates: int) -> int:
    """A seed small enough for every supported environment's ``reset(seed=...)``."""
    return derive_seed(run_seed, purpose, *coordinates, bits=ENV_SEED_BITS)


def uniform_index(run_seed: int, purpose: str, n: int, *coordinates: int) -> int:
    """A uniform choice in ``range(n)``; the modulo bias of a 63-bit draw is below 1e-15."""
    return derive_seed(run_seed, purpose, *coordinates) % n


def bernoulli(run_seed: int, purpose: str, p: float, *coordinates: int) -> bool:
    """True with probability ``p``."""
    return derive_seed(run_seed, purpose, *coordinates) < p * (1 << SEED_BITS)
