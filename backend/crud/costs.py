"""What a run will cost on this installation: the engine's estimate, timed by the speed
measured on the stored generations of the same env."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from worker.evolution.config import RunConfig
from worker.evolution.cost import CostEstimate, estimate

from ..models import Generation, Run
from ..status import RunStatus

SPEED_GENERATIONS = 200  # the latest stored generations of an env that its speed is read from


def measured_speed(session: Session, env_id: str) -> float | None:
    """Frames per second per worker on this installation for ``env_id``: its latest stored
    generations' frames over the worker time they took (None before any)."""
    latest = (select(Generation.frames_generation,
                     (Generation.evaluation_wall_s + Generation.validation_wall_s).label("wall"))
              .join(Run, Run.id == Generation.run_id).where(Run.env_id == env_id)
              .order_by(Generation.id.desc()).limit(SPEED_GENERATIONS).subquery())
    frames, wall = session.execute(select(func.sum(latest.c.frames_generation),
                                          func.sum(latest.c.wall))).one()
    return float(frames) / float(wall) if frames and wall else None


def cost_estimate(session: Session, config: RunConfig, workers: int, *, repeats: int = 1,
                  exclude: Sequence[int] = ()) -> CostEstimate:
    """The run's expected cost, timed by this installation's measured speed for its env and
    its share of the workers beside the runs already active (``exclude``: the runs of this
    request, already stored, counted through ``repeats`` instead)."""
    active = session.scalar(select(func.count()).select_from(Run).where(
        Run.status.in_([RunStatus.QUEUED, RunStatus.RUNNING]), Run.id.not_in(list(exclude))))
    return estimate(config, measured_speed(session, config.env.id), max(1, workers),
                    sharing_runs=int(active or 0) + repeats - 1)
