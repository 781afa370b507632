"""worker/evolution/seeding.py: every draw a pure function of the run seed and coordinates."""

from __future__ import annotations

from worker.evolution import seeding


def test_a_seed_is_a_pure_function_of_its_run_seed_purpose_and_coordinates():
    a = seeding.derive_seed(7, seeding.PURPOSE_MUTATION, 3, 11)
    assert a == seeding.derive_seed(7, seeding.PURPOSE_MUTATION, 3, 11)
    others = {seeding.derive_seed(8, seeding.PURPOSE_MUTATION, 3, 11),
              seeding.derive_seed(7, seeding.PURPOSE_INIT, 3, 11),
              seeding.derive_seed(7, seeding.PURPOSE_MUTATION, 11, 3),
              seeding.derive_seed(7, seeding.PURPOSE_MUTATION, 3)}
    assert a not in others and len(others) == 4


def test_seeds_fit_their_bit_widths():
    seeds = [seeding.derive_seed(s, seeding.PURPOSE_INIT, g) for s in range(50) for g in range(50)]
    assert all(0 <= s < 2**seeding.SEED_BITS for s in seeds) and max(seeds) >= 2**62
    envs = [seeding.env_seed(s, seeding.PURPOSE_TRAIN_EPISODE, 0) for s in range(2000)]
    assert all(0 <= s < 2**seeding.ENV_SEED_BITS for s in envs) and max(envs) >= 2**30


def test_uniform_indices_cover_the_range_evenly():
    counts = [0] * 10
    for i in range(10_000):
        counts[seeding.uniform_index(3, seeding.PURPOSE_PARENT, 10, 0, i)] += 1
    assert min(counts) > 900 and max(counts) < 1100


def test_bernoulli_draws_come_true_at_their_probability():
    hits = sum(seeding.bernoulli(5, seeding.PURPOSE_HYPER_TARGET, 0.3, 0, i)
               for i in range(10_000))
    assert 2850 < hits < 3150
    assert not any(seeding.bernoulli(5, "x", 0.0, i) for i in range(1000))
    assert all(seeding.bernoulli(5, "x", 1.0, i) for i in range(1000))
