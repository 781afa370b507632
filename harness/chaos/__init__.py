"""Chaos through the real processes: seeded schedules of faults at random moments of one run.

The package reads from the ground up: ``outcome`` (what a schedule records), ``reading`` (the
run read from the database, and the waits), ``systems`` (``hne up``, and separate processes on
Postgres), one module per fault family (``worker_faults``, ``server_faults``,
``redis_faults``), and ``schedule``, which lands every fault of a system in a seeded order and
compares the run with the in-process one.

Used by tests/worker/test_chaos.py, by bench/bench_chaos.py (more schedules, one table) and,
for its reading and waits, by harness/partitions.py.
"""

from harness.chaos.outcome import Fault, Outcome
from harness.chaos.reading import RunReader, poll, wait_for_end, wait_for_generations
from harness.chaos.schedule import (
    CONFIG,
    FAULTS,
    RECOVERY_LIMIT_S,
    STALL_LIMIT_S,
    TAIL_GENERATIONS,
    UP_STOP_LIMIT_S,
    inject,
    play_reference,
    reference_run,
    run_schedule,
    side_by_side,
)
from harness.chaos.systems import ChaosSystem, SeparateSystem, UpSystem

__all__ = ["CONFIG", "FAULTS", "RECOVERY_LIMIT_S", "STALL_LIMIT_S", "TAIL_GENERATIONS",
           "UP_STOP_LIMIT_S", "ChaosSystem", "Fault", "Outcome", "RunReader", "SeparateSystem",
           "UpSystem", "inject", "play_reference", "poll", "reference_run", "run_schedule",
           "side_by_side", "wait_for_end", "wait_for_generations"]
