"""Chaos soak: seeded schedules of faults through the real processes, one table of recoveries.

The harness is the suite's (harness/chaos/): every fault of each system — a worker
SIGKILLed mid-chunk, twice in a row, both at once; the API SIGKILLed; FLUSHALL; Redis
SIGKILLed; through ``hne up`` also the supervisor stopped and started again — lands while a
chunk runs, in an order and with pauses drawn from the schedule's seed. Recovery is the time
from the end of a fault's own cost to the run's next stored generation. After the last fault
the run plays a few more generations and is cancelled; what it stored must equal as many
generations of the in-process run.

Usage: python bench/bench_chaos.py [schedules per system] [first seed]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import sys
import tempfile
import time
from pathlib import Path

from harness.chaos import (
    CONFIG,
    RECOVERY_LIMIT_S,
    TAIL_GENERATIONS,
    Outcome,
    SeparateSystem,
    UpSystem,
    play_reference,
    reference_run,
    run_schedule,
)
from harness.databases import postgres_database

from _markdown import table, write_section


def _row(outcome: Outcome) -> list[object]:
    worst = max(outcome.faults, key=lambda f: f.recovery_s)
    stops = ", ".join(f"{s:.1f}" for s in outcome.up_stop_s) or "–"
    return [outcome.system, outcome.seed, " → ".join(f.name for f in outcome.faults),
            f"{worst.recovery_s:.1f} s ({worst.name})", f"{outcome.longest_gap_s:.1f} s",
            stops, "**yes**" if outcome.identical and outcome.status == "cancelled" else
            f"**no** ({outcome.status})", outcome.generations, f"{outcome.wall_s:.0f} s"]


def main() -> None:
    schedules = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    first_seed = int(sys.argv[2]) if len(sys.argv) > 2 else 101
    start = time.monotonic()
    reference = play_reference()  # not the suite's cached copy: its time is reported
    reference_s = time.monotonic() - start

    def prefix(generations: int) -> dict[str, list]:
        if generations > len(reference["fitness"]):
            return reference_run(generations)
        return {key: values[:generations] for key, values in reference.items()}

    outcomes = []
    for k in range(schedules):
        with tempfile.TemporaryDirectory() as tmp:
            system = UpSystem(Path(tmp))
            try:
                outcomes.append(run_schedule(system, first_seed + k, prefix))
            finally:
                system.close()
        with tempfile.TemporaryDirectory() as tmp, postgres_database() as url:
            system = SeparateSystem(Path(tmp), url)
            try:
                outcomes.append(run_schedule(system, first_seed + 100 + k, prefix))
            finally:
                system.close()
        print(table(["system", "seed", "faults"], [o_[:3] for o_ in map(_row, outcomes)]))
    recoveries = [f.recovery_s for o in outcomes for f in o.faults]
    body = table(["system", "schedule seed", "faults, in the order injected",
                  "longest recovery", "longest gap between generations",
                  "supervisor stop (s)", "identical to in-process", "generations stored",
                  "wall"],
                 [_row(o) for o in outcomes])
    body += (f"\n\n{len(recoveries)} faults in {len(outcomes)} schedules; every recovery "
             f"{'within' if max(recoveries) <= RECOVERY_LIMIT_S else 'NOT within'} the "
             f"{RECOVERY_LIMIT_S:.0f} s the suite allows (longest {max(recoveries):.1f} s, "
             f"median {sorted(recoveries)[len(recoveries) // 2]:.1f} s). The run: CartPole-v1 "
             f"capped at {CONFIG['env']['max_episode_frames']} steps, N = "
             f"{CONFIG['population_size']} × {CONFIG['episodes_per_individual']} episodes, "
             f"cancelled {TAIL_GENERATIONS} generations after the last fault, chunks of "
             f"{CONFIG['chunk_size']} (evaluation) and {CONFIG['validation_chunk_size']} "
             f"(validation); the in-process reference ({len(reference['fitness'])} generations) "
             f"took {reference_s:.0f} s. Recovery: "
             "from the end of a fault's own cost (a supervisor's restart, a process "
             "manager's 1 s restart delay) to the next generation stored; a killed worker's "
             "chunk is found dead by its incarnation's heartbeat (6 s TTL) and re-enqueued by "
             "the reconciler (every 5 s); a restarted worker also reloads torch and "
             "gymnasium. The same harness runs 5 schedules in `make test`, those of one system "
             "side by side (tests/worker/test_chaos.py).")
    write_section("chaos", "Faults through the real processes: recovery and results", body)


if __name__ == "__main__":
    main()
