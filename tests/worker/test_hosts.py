"""Worker hosts of their own, cut off, paused and restarted under: results exactly once.

Three worker "machines" and the server side in network namespaces of their own
(harness/hosts.py), the workers started as the README starts one on another machine, one of
them on a clock minutes off. One seeded schedule (harness/partitions.py) lands every fault: a
host's link down, a host partitioned from Redis and from Postgres (its packets dropped), a
host's link degraded (5% loss each way, 200 ± 100 ms added to its round trips), a host paused
(SIGSTOP) past its heartbeat, Redis restarted with its data lost, Postgres killed
and restarted, the API killed. The run's generations must equal the in-process run bit for
bit, the database's recorded history must hold every chunk and generation exactly once (a
chunk accepted twice or after its phase ended fails it: that is what a woken worker's late
store would be without ``crud.store_chunk``'s fence), and each fault must be recovered from
within 60 s of its end.
"""

from __future__ import annotations

import subprocess

import pytest

from harness import history, hosts
from harness.partitions import (
    FAULTS,
    RECOVERY_LIMIT_S,
    clock_skew,
    libpq,
    recent_output,
    run_schedule,
)

SEED = 7
pytestmark = pytest.mark.skipif(hosts.available() is not None,
                                reason=f"worker hosts: {hosts.available()}")


def test_worker_hosts_cut_off_paused_and_restarted_under_store_every_result_exactly_once(
        tmp_path):
    """Over 60 s: eight faults one after another, each host fault held past a worker's
    heartbeat TTL (so that its host is judged dead: 7 to 10 s) and each recovery a stored
    generation plus, for a host, a chunk of its accepted again; the run itself is CartPole of
    20 steps, a few tenths of a second a generation, cancelled after the last fault."""
    lab = hosts.Lab(tmp_path, hosts=3, skew_s=clock_skew(SEED))
    names = [lab.server, *(host.netns for host in lab.hosts)]
    try:
        lab.start_server()
        history.install(libpq(lab.database_url))
        for host in lab.hosts:
            lab.start_worker(host)
        outcome = run_schedule(lab, SEED)
        output = recent_output(lab)
    finally:
        lab.close()
    assert not outcome.history.violations, f"{outcome.history.violations}\n{output}"
    assert outcome.identical, "the run's generations differ from the in-process run"
    assert outcome.status == "cancelled"
    slow = {f"{f.name} on {f.host}": round(f.recovery_s, 1) for f in outcome.faults
            if f.recovery_s > RECOVERY_LIMIT_S}
    assert not slow, f"faults recovered from too slowly: {slow}"
    assert sorted(f.name for f in outcome.faults) == sorted(FAULTS)
    left = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert not [name for name in names if name in left], "the lab left namespaces behind"
