"""Which active runs are stalled, and why: judged from the database and the queue's state.

A run makes progress by storing chunks and generations. It is *stalled* when nothing has been
stored for longer than its work should take: three times its slowest stored phase (a chunk
never takes longer than the whole phase it is part of), at least ``STALL_FLOOR_S`` (the
reconciler repairs lost or dead work within ~20 s). Before anything is measured, the bound is
the floor, or ``UNMEASURED_BUSY_S`` while a live worker is on one of the run's jobs (a first
Atari chunk can take minutes). The reason says what the queue shows: no live worker, the queue
unreachable, a worker on the run's job for too long, or no job of the run anywhere.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from .queue import BF16_QUEUE, QUEUE_NAME, queue_name, run_job_prefix
from .status import RunStatus

STALL_FLOOR_S = 60.0
STALL_FACTOR = 3.0
UNMEASURED_BUSY_S = 1800.0


def judge(progress: list[dict[str, Any]], queue: dict[str, Any],
          now: datetime | None = None) -> list[dict[str, Any]]:
    """One entry per active run: idle time, the bound it is held to, stalled and why.

    ``progress``: rows of ``crud.active_progress``; ``queue``: what ``queue_status.status`` says."""
    now = now or datetime.now(UTC)
    live = [w for w in queue.get("workers", []) if w.get("alive")]
    judged = []
    for row in progress:
        idle_s = max(0.0, (now - row["last_progress_at"]).total_seconds())
        prefix = run_job_prefix(row["run_id"])
        wanted = queue_name(row.get("numerics"))
        busy = [w["current_job"] for w in live
                if (w.get("current_job") or "").startswith(prefix)]
        if row["slowest_phase_s"]:
            bound = max(STALL_FLOOR_S, STALL_FACTOR * row["slowest_phase_s"])
        else:
            bound = UNMEASURED_BUSY_S if busy else STALL_FLOOR_S
        stalled = row["status"] == RunStatus.RUNNING and idle_s > bound
        reason = None
        if stalled:
            if not queue.get("available"):
                reason = f"the queue is unreachable ({queue.get('reason', 'unknown')})"
            elif not live:
                reason = "no live worker: start one (hne worker, or hne up)"
            elif not any(wanted in w.get("queues", [QUEUE_NAME]) for w in live):
                flag = " --numerics bf16" if wanted == BF16_QUEUE else ""
                reason = (f"no live worker reads the run's queue {wanted}: start one "
                          f"(hne worker{flag})")
            elif busy:
                reason = (f"worker job {busy[0]} has run {idle_s:.0f} s without storing "
                          f"anything, longer than expected (at most {bound:.0f} s)")
            else:
                reason = (f"nothing stored for {idle_s:.0f} s (expected within {bound:.0f} s) "
                          "and no worker is on the run's jobs")
        judged.append({"run_id": row["run_id"], "status": row["status"],
                       "last_progress_at": row["last_progress_at"].isoformat(),
                       "idle_s": round(idle_s, 1), "expected_within_s": round(bound, 1),
                       "stalled": stalled, "reason": reason})
    return judged
