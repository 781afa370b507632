"""Reading a run from the database while its processes die around it (the API may be down
mid-fault, so the harness never asks it), and the waits built on that.

Used by the chaos schedules and by the worker-hosts schedules (harness/partitions.py)."""

from __future__ import annotations

import time

import numpy as np
from sqlalchemy import create_engine, select
from sqlalchemy.orm import Session

from backend.models import Elite, Generation, Run


class RunReader:
    def __init__(self, database_url: str, run_id: int) -> None:
        self.engine = create_engine(database_url, pool_pre_ping=True)  # a restarted database
        self.run_id = run_id

    def progress(self) -> tuple[int, str]:
        with Session(self.engine) as session:
            row = session.execute(select(Run.generations_done, Run.status)
                                  .where(Run.id == self.run_id)).one()
        return int(row[0]), str(row[1])

    def run(self) -> Run:
        with Session(self.engine, expire_on_commit=False) as session:
            return session.get(Run, self.run_id)

    def generations(self) -> list[tuple[list[float], float, int, dict, float]]:
        with Session(self.engine) as session:
            gens = session.scalars(select(Generation).where(Generation.run_id == self.run_id)
                                   .order_by(Generation.index)).all()
            elites = {e.generation: e.genome for e in session.scalars(
                select(Elite).where(Elite.run_id == self.run_id))}
            return [(np.frombuffer(g.fitness, dtype="<f8").tolist(), g.elite_validation_mean,
                     g.frames_total, elites[g.index], g.created_at.timestamp()) for g in gens]

    def close(self) -> None:
        self.engine.dispose()


def poll(predicate, timeout: float, what: str, every: float = 0.02, describe=None):
    """``predicate()``'s first true value within ``timeout``; an error naming ``what`` (and
    ``describe()``) if none came. An exception counts as not yet: Redis or the database may
    be restarting under the harness."""
    deadline = time.monotonic() + timeout
    error: Exception | None = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
        except Exception as exc:
            value, error = None, exc
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what} (last error: "
                         f"{error!r}; {describe() if describe else ''})")


def wait_for_end(reader: RunReader, stall_s: float, most_s: float, describe) -> None:
    """Until the run is no longer running; an error if it stalls for ``stall_s``."""
    wait_for_generations(reader, None, stall_s, most_s, describe)


def wait_for_generations(reader: RunReader, target: int | None, stall_s: float, most_s: float,
                         describe) -> None:
    """Until the run has stored ``target`` generations (``None``: until it is no longer
    running), or has ended; an error if it stores none for ``stall_s`` (stuck, not slow: a
    loaded machine is slow, never silent) or is not there after ``most_s`` in all."""
    start = last_change = time.monotonic()
    seen = -1
    while True:
        try:
            done, status = reader.progress()
        except Exception:  # the database restarting under us: ask again
            done, status = seen, "running"
        if status != "running" or (target is not None and done >= target):
            return
        now = time.monotonic()
        if done != seen:
            seen, last_change = done, now
        if now - last_change > stall_s or now - start > most_s:
            what = (f"no generation stored for {now - last_change:.0f} s" if
                    now - last_change > stall_s else f"not done after {now - start:.0f} s")
            awaited = "the run's end" if target is None else f"generation {target}"
            raise AssertionError(f"{awaited}: {what} (at generation {seen}; {describe()})")
        time.sleep(0.1)
