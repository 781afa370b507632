"""Worker hosts soak: seeded schedules of network, process and clock faults across three worker
hosts in network namespaces of their own (harness/hosts.py, harness/partitions.py), one table.

Each schedule is a fresh lab (its own Postgres data directory, Redis, API and three workers
started as the README starts them on other machines, one on a clock minutes off), one run, and
every fault in a seeded order: a host's link down; a host partitioned from Redis, and from
Postgres (packets dropped both ways); a host's link degraded (5% of packets lost each way,
200 ± 100 ms added to its round trips with the services); a host paused past its heartbeat;
Redis restarted with its data lost; Postgres SIGKILLed and restarted; the API SIGKILLed.
Recovery: from a fault's
end to the next generation stored and (a host's fault) that host's next chunk accepted. The
database's recorded history (harness/history.py) is checked for lost, duplicated and late
chunks, and the run's generations against the in-process run.

Usage: python bench/bench_hosts.py [schedules] [first seed]   (root; tests/worker/test_hosts.py
runs one schedule)
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import signal
import statistics
import sys
import tempfile
from pathlib import Path

from harness import history, hosts
from harness.partitions import (
    CONFIG,
    RECOVERY_LIMIT_S,
    Outcome,
    clock_skew,
    libpq,
    run_schedule,
)

from _markdown import table, write_section


def one(seed: int) -> tuple[Outcome, dict[int, float]]:
    skew = clock_skew(seed)
    with tempfile.TemporaryDirectory() as tmp:
        lab = hosts.Lab(Path(tmp), hosts=3, skew_s=skew)
        try:
            lab.start_server()
            history.install(libpq(lab.database_url))
            for host in lab.hosts:
                lab.start_worker(host)
            return run_schedule(lab, seed), skew
        finally:
            lab.close()


def _row(outcome: Outcome, skew: dict[int, float]) -> list[object]:
    (host, offset), = skew.items()
    worst = max(outcome.faults, key=lambda f: f.recovery_s)
    checked = outcome.history
    return [outcome.seed, f"host{host} {offset / 60:+.1f} min",
            " → ".join(f"{f.name}" + ("" if f.host == "server" else f" ({f.host})")
                       for f in outcome.faults),
            f"{worst.recovery_s:.1f} s ({worst.name})", outcome.chunks_accepted,
            outcome.late_refused, len(checked.lost), len(checked.duplicated), len(checked.late),
            "**yes**" if outcome.identical else "**no**", f"{outcome.wall_s:.0f} s"]


def main() -> None:
    schedules = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    first_seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1001
    if (why := hosts.available()) is not None:
        raise SystemExit(f"bench_hosts: {why}")
    # SIGTERM as an exit, so that the lab in progress removes its namespaces and processes.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    done = []
    for k in range(schedules):
        outcome, skew = one(first_seed + k)
        done.append((outcome, skew))
        print(table(["seed", "clock", "faults"], [_row(*done[-1])[:3]]), flush=True)
    recoveries = [f.recovery_s for o, _ in done for f in o.faults]
    clean = all(not o.history.violations and o.identical for o, _ in done)
    body = table(["schedule seed", "clock off", "faults, in the order injected (host)",
                  "longest recovery", "chunks accepted", "late chunks refused", "lost",
                  "duplicated", "accepted late", "identical to in-process", "wall"],
                 [_row(*d) for d in done])
    body += (
        f"\n\n{len(recoveries)} faults in {len(done)} schedules: lost, duplicated and late "
        f"chunks {'0 in every schedule' if clean else 'FOUND (see the table)'}; every recovery "
        f"{'within' if max(recoveries) <= RECOVERY_LIMIT_S else 'NOT within'} "
        f"{RECOVERY_LIMIT_S:.0f} s (longest {max(recoveries):.1f} s, median "
        f"{statistics.median(recoveries):.1f} s). A host's fault is held "
        "7–10 s (past the 6 s heartbeat TTL: cut off or paused, its chunk runs again elsewhere; "
        "degraded, it stays alive and plays on slowly); *late chunks "
        "refused* counts the chunks a woken or healed host then offered for a phase the run "
        "had left (crud.store_chunk's fence; without it they are accepted a second time, and "
        "the history check fails the schedule). The run: CartPole-v1 capped at "
        f"{CONFIG['env']['max_episode_frames']} steps, N = {CONFIG['population_size']}, "
        f"chunks of {CONFIG['chunk_size']}, cancelled once the last fault is recovered from; "
        "its stored generations are compared with as many of the in-process run. This kernel "
        "has no netem qdisc, so *degrade* is made otherwise: the loss by nftables (`numgen "
        "random mod 100 < 5 drop` on both ends' input), the delay by the lab's relay "
        "(harness/relay.py, after Toxiproxy) on the host's traffic to the services.")
    write_section("hosts", "Worker hosts in network namespaces: partitions, pauses, skewed "
                  "clocks", body)


if __name__ == "__main__":
    main()
