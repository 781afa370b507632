"""The run status state machine (the only legal moves between statuses), and a replay's
statuses."""

from __future__ import annotations

from enum import StrEnum

from .exceptions import InvalidTransitionError


class RunStatus(StrEnum):
    # A sweep's run waiting for its turn: the sweep plays at most ``parallel`` runs at once, and
    # a worker's reconciler moves the next waiting run to queued as one ends (crud.sweeps).
    WAITING = "waiting"
    QUEUED = "queued"
    RUNNING = "running"
    PAUSED = "paused"
    COMPLETED = "completed"
    FAILED = "failed"
    CANCELLED = "cancelled"


class ReplayStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    COMPLETED = "completed"
    FAILED = "failed"


REPLAY_FINISHED = frozenset({ReplayStatus.COMPLETED, ReplayStatus.FAILED})


TRANSITIONS: dict[RunStatus, frozenset[RunStatus]] = {
    RunStatus.WAITING: frozenset({RunStatus.QUEUED, RunStatus.CANCELLED}),
    RunStatus.QUEUED: frozenset({RunStatus.RUNNING, RunStatus.PAUSED, RunStatus.CANCELLED,
                                 RunStatus.FAILED}),
    RunStatus.RUNNING: frozenset({RunStatus.PAUSED, RunStatus.COMPLETED, RunStatus.FAILED,
                                  RunStatus.CANCELLED}),
    RunStatus.PAUSED: frozenset({RunStatus.QUEUED, RunStatus.CANCELLED}),
    RunStatus.COMPLETED: frozenset(),
    RunStatus.FAILED: frozenset(),
    RunStatus.CANCELLED: frozenset(),
}
FINISHED = frozenset({RunStatus.COMPLETED, RunStatus.FAILED, RunStatus.CANCELLED})
ACTIVE = frozenset({RunStatus.QUEUED, RunStatus.RUNNING})  # runs that have work on the queue


def check_transition(current: str, target: RunStatus) -> RunStatus:
    """``target`` if the move from ``current`` is legal, else InvalidTransitionError."""
    source = RunStatus(current)
    if target not in TRANSITIONS[source]:
        allowed = ", ".join(sorted(TRANSITIONS[source])) or "none (it is finished)"
        raise InvalidTransitionError(
            f"status: a {source} run cannot become {target} (allowed: {allowed})",
            field="status")
    return target
