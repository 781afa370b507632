"""What a chaos schedule records: each fault's timings, and the run's end.

The ground of harness/chaos/: the systems, the fault families and the schedule all write into
these, and import nothing of each other through them."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Fault:
    name: str
    injected_at: float = 0.0
    ready_at: float = 0.0  # when the fault's own cost was paid (e.g. the supervisor is up)
    recovered_at: float = 0.0
    generation: int = 0  # generations stored when it was recovered from

    @property
    def recovery_s(self) -> float:
        return self.recovered_at - self.ready_at


@dataclass
class Outcome:
    system: str
    seed: int
    faults: list[Fault] = field(default_factory=list)
    identical: bool = False
    status: str = ""
    error: str | None = None
    generations: int = 0  # stored when the run ended (cancelled after the tail)
    wall_s: float = 0.0
    longest_gap_s: float = 0.0
    restarts_logged: int = 0
    up_stop_s: list[float] = field(default_factory=list)

    @property
    def longest_recovery_s(self) -> float:
        return max((f.recovery_s for f in self.faults), default=0.0)
