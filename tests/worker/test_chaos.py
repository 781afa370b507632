"""Faults at random moments through the real processes cost time, never results.

Each schedule (harness/chaos/) lands every fault of its system while a chunk is in progress
— a worker SIGKILLed, twice in a row, both at once; the API SIGKILLed; Redis flushed and
Redis SIGKILLed; through ``hne up`` also the supervisor stopped and started again — in an
order and with pauses drawn from the schedule's seed. Each fault must be recovered from (the
next generation stored) within ``RECOVERY_LIMIT_S`` of its own cost; the run must then play
``TAIL_GENERATIONS`` more without a stall (``STALL_LIMIT_S`` without a stored generation
fails it, with every job Redis holds named) and stop when cancelled; what it stored must
equal as many generations of the in-process run, bit for bit. A supervisor must stop within
10 s, and restarts must be a handful, not a crash loop.

The schedules of one system run side by side (``side_by_side``): each on a system of its own,
so that their waits — a heartbeat expiring, a process restarting — overlap.
"""

from __future__ import annotations

import contextlib

from harness.chaos import (
    RECOVERY_LIMIT_S,
    TAIL_GENERATIONS,
    UP_STOP_LIMIT_S,
    Outcome,
    SeparateSystem,
    UpSystem,
    side_by_side,
)


def _assert_recovered(seed: int, outcome: Outcome | BaseException) -> None:
    if isinstance(outcome, BaseException):
        raise AssertionError(f"schedule {seed}: {outcome}") from outcome
    assert outcome.status == "cancelled", (seed, outcome.status, outcome.error)
    assert outcome.identical, (f"schedule {seed}: the {outcome.generations} generations stored "
                               "under faults differ from the in-process run's")
    assert outcome.generations >= outcome.faults[-1].generation + TAIL_GENERATIONS, seed
    slow = {f.name: round(f.recovery_s, 1) for f in outcome.faults
            if f.recovery_s > RECOVERY_LIMIT_S}
    assert not slow, f"schedule {seed}: faults recovered from too slowly: {slow}"


def test_hne_up_survives_three_seeded_schedules_of_faults_bit_identically(tmp_path):
    """Over 60 s: three schedules of seven faults each, every recovery a heartbeat's expiry
    (6 s) plus the reconciler's round (5 s) or a process's restart, then the tail; they run
    side by side, so the test costs about one schedule's waits."""
    seeds = (1, 2, 3)
    systems = {}
    try:
        for seed in seeds:
            (tmp_path / str(seed)).mkdir()
            systems[seed] = UpSystem(tmp_path / str(seed))
        outcomes = side_by_side(systems)
    finally:
        for system in systems.values():
            system.close()
    for seed in seeds:
        outcome = outcomes[seed]
        _assert_recovered(seed, outcome)
        assert all(s <= UP_STOP_LIMIT_S for s in outcome.up_stop_s), (seed, outcome.up_stop_s)
        # Seven processes are killed per schedule (and a worker may exit when Redis dies
        # under it): a restart each, never a crash loop of a restarted worker clashing with
        # its ghost.
        assert outcome.restarts_logged <= 15, (seed, outcome.restarts_logged)


def test_separate_workers_on_postgres_survive_two_seeded_schedules_of_faults(tmp_path):
    """Over 60 s: two schedules of six faults each (as above, less the supervisor), side by
    side, each on a Postgres database and a redis-server of its own."""
    from harness.databases import postgres_database

    seeds = (4, 5)
    systems = {}
    with contextlib.ExitStack() as stack:
        try:
            for seed in seeds:
                (tmp_path / str(seed)).mkdir()
                systems[seed] = SeparateSystem(tmp_path / str(seed),
                                               stack.enter_context(postgres_database()))
            outcomes = side_by_side(systems)
        finally:
            for system in systems.values():
                system.close()
    for seed in seeds:
        _assert_recovered(seed, outcomes[seed])
