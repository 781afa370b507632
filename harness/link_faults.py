"""The faults a worker host's network and process can suffer in a lab (harness/hosts.py).

- ``cut``: its link down; it is cut from everything at once (sends fail, as on a pulled cable);
- ``partition``: the packets between it and Redis, or Postgres, dropped on both ends by
  ``ip rule ... blackhole`` (a connection hangs, as behind a dead switch port);
- ``degrade``: its link made bad but not dead. ``LOSS_PERCENT`` of the packets each way are
  dropped by the kernel (nftables' ``numgen random``, on both ends' input, so a sender sees
  nothing, as on a lossy wire), and its traffic with the services is held ``DELAY_S`` (drawn
  per piece) by the lab's relay (harness/relay.py): the issue's netem line, ``200 ms ± 100 ms,
  5% loss``, made without netem, which this kernel lacks;
- ``pause``: its worker SIGSTOPped past its heartbeat's TTL, then SIGCONTed: it wakes holding
  whatever it held;
- ``heal``: every one of these lifted.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time

from harness.hosts import SERVICES, Host, Lab, ip

LOSS_PERCENT = 5
DELAY_S = (0.1, 0.3)
TABLE = "hne_degrade"


def cut(lab: Lab, host: Host) -> None:
    ip("link", "set", host.device, "down", netns=host.netns)


def partition(lab: Lab, host: Host, service: str) -> None:
    """Drop every packet between ``host`` and one service, on both ends."""
    port = str(SERVICES[service])
    rules = [[host.netns, "to", host.head, "ipproto", "tcp", "dport", port],
             [lab.server, "from", host.head, "to", host.address, "ipproto", "tcp",
              "sport", port]]
    for netns, *rule in rules:
        ip("rule", "add", *rule, "blackhole", netns=netns)
        host.rules.append([netns, *rule])


def degrade(lab: Lab, host: Host) -> None:
    """Lose ``LOSS_PERCENT`` of the packets between ``host`` and the server each way, and
    delay its services' traffic by ``DELAY_S``."""
    for netns, peer in ((host.netns, host.head), (lab.server, host.address)):
        _nft(netns, f"add table inet {TABLE}")
        _nft(netns, f"add chain inet {TABLE} input {{ type filter hook input priority 0 ; }}")
        _nft(netns, f"add rule inet {TABLE} input ip saddr {peer} numgen random mod 100 "
                    f"< {LOSS_PERCENT} drop")
        host.degraded.append(netns)
    lab.relay_control(host).write_text(f"{DELAY_S[0]} {DELAY_S[1]}")


def heal(lab: Lab, host: Host) -> None:
    """Every partition and degradation of ``host`` lifted, and its link up."""
    while host.rules:
        netns, *rule = host.rules.pop()
        ip("rule", "del", *rule, "blackhole", netns=netns)
    while host.degraded:
        _nft(host.degraded.pop(), f"delete table inet {TABLE}")
    lab.relay_control(host).unlink(missing_ok=True)
    ip("link", "set", host.device, "up", netns=host.netns)


def pause(pid: int, seconds: float) -> None:
    """SIGSTOP a process for ``seconds`` (longer than its heartbeat's TTL: judged dead), then
    SIGCONT: it wakes holding whatever it held."""
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)


def _nft(netns: str, command: str) -> None:
    done = subprocess.run(["ip", "netns", "exec", netns, "nft", command], capture_output=True,
                          text=True)
    if done.returncode != 0:
        raise RuntimeError(f"nft {command} in {netns}: {done.stderr.strip()}")
