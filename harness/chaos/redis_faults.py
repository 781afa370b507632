"""Faults of Redis, which holds only what can be rebuilt: every key dropped (FLUSHALL, the
queue and every heartbeat with it), and the server SIGKILLed. The database is the source of
truth; the reconciler enqueues again what the run still needs."""

from __future__ import annotations

from typing import TYPE_CHECKING

from redis import Redis

if TYPE_CHECKING:
    from harness.chaos.outcome import Outcome
    from harness.chaos.systems import ChaosSystem


def flushall(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    Redis.from_url(system.redis_url).flushall()


def kill_redis(system: ChaosSystem, busy: int, outcome: Outcome) -> None:
    system.kill_redis()


FAULTS = {"flushall": flushall, "kill_redis": kill_redis}
