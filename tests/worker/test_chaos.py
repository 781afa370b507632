"""Faults at random moments through the real processes cost time, never results.

Each schedule (harness/chaos.py) lands every fault of its system while a chunk is in
progress — a worker SIGKILLed, twice in a row, both at once; the API SIGKILLed; Redis flushed
and Redis SIGKILLed; through ``hne up`` also the supervisor stopped and started again — in an
order and with pauses drawn from the schedule's seed. The run must end bit-identical to the
in-process run, each fault must be recovered from (the next generation stored) within
``RECOVERY_LIMIT_S`` of its own cost, the run must then play on to its end without a stall
(``STALL_LIMIT_S`` without a stored generation fails it, with every job Redis holds named), a
supervisor must stop within 10 s, and restarts must be a handful, not a crash loop.
"""

from __future__ import annotations

import pytest

from harness.chaos import (
    RECOVERY_LIMIT_S,
    UP_STOP_LIMIT_S,
    Outcome,
    SeparateSystem,
    UpSystem,
    reference_run,
    run_schedule,
)


def _assert_recovered(outcome: Outcome) -> None:
    assert outcome.status == "completed", outcome.error
    assert outcome.identical, "the run under faults differs from the in-process run"
    slow = {f.name: round(f.recovery_s, 1) for f in outcome.faults
            if f.recovery_s > RECOVERY_LIMIT_S}
    assert not slow, f"faults recovered from too slowly: {slow}"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hne_up_survives_a_seeded_schedule_of_faults_bit_identically(tmp_path, seed):
    system = UpSystem(tmp_path)
    try:
        outcome = run_schedule(system, seed, reference_run)
    finally:
        system.close()
    _assert_recovered(outcome)
    assert all(s <= UP_STOP_LIMIT_S for s in outcome.up_stop_s), outcome.up_stop_s
    # Seven processes are killed per schedule (and a worker may exit when Redis dies under
    # it): a restart each, never a crash loop of a restarted worker clashing with its ghost.
    assert outcome.restarts_logged <= 15, outcome.restarts_logged


@pytest.mark.parametrize("seed", [4, 5])
def test_separate_workers_on_postgres_survive_a_seeded_schedule_of_faults(tmp_path, seed):
    from harness.databases import postgres_database

    with postgres_database() as database_url:
        system = SeparateSystem(tmp_path, database_url)
        try:
            outcome = run_schedule(system, seed, reference_run)
        finally:
            system.close()
    _assert_recovered(outcome)
