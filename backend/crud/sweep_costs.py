"""A sweep's cost before it starts: every run's estimate summed, timed by this installation's
measured speed with the sweep's share of the workers, its points' size warnings, and the caps
its request sets."""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from worker.evolution.config import RunConfig
from worker.evolution.cost import estimate
from worker.evolution.sizes import parameter_counts, size_warnings

from ..exceptions import InvalidRequestError, LimitExceededError
from ..models import Run
from ..schemas import SweepCreate, SweepEstimate
from ..status import ACTIVE
from .costs import measured_speed


def sweep_estimate(session: Session, configs: Sequence[RunConfig], seeds: int, parallel: int,
                   workers: int, exclude: Sequence[int] = ()) -> SweepEstimate:
    """Frames summed over every run, and the wall time at this installation's measured speed
    per env with the sweep's share of the workers: ``parallel`` of its runs beside the runs
    active now (``exclude``: the sweep's own, already stored)."""
    costs = [estimate(c) for c in configs]
    active = int(session.scalar(select(func.count()).select_from(Run).where(
        Run.status.in_(list(ACTIVE)), Run.id.not_in(list(exclude)))) or 0)
    playing = min(parallel, len(configs) * seeds)
    share = max(1, workers) * playing / (playing + active)
    speeds = {env: measured_speed(session, env) for env in {c.env.id for c in configs}}
    unknown = sorted(env for env, speed in speeds.items() if not speed)
    wall = None if unknown else sum(
        seeds * (cost.total_frames + cost.test.frames) / (speeds[c.env.id] * share)
        for c, cost in zip(configs, costs, strict=True))
    warnings = [f"no run of {env} has played on this installation yet: the wall time is "
                "unknown until one has" for env in unknown] + _size_warnings(configs)
    known = [s for s in speeds.values() if s]
    return SweepEstimate(
        points=len(configs), runs=len(configs) * seeds,
        total_frames=seeds * sum(c.total_frames for c in costs),
        test_frames=seeds * sum(c.test.frames for c in costs),
        run_frames_max=max(c.total_frames for c in costs),
        frames_per_second=min(known) if known else None, workers=max(1, workers),
        sharing_runs=active, wall_s=wall, warnings=warnings)


def _size_warnings(configs: Sequence[RunConfig]) -> list[str]:
    """What the run check warns of each point's sizes (a genome larger than its policy...),
    once per warning, naming the points it is about."""
    found: dict[str, list[int]] = {}
    for i, config in enumerate(configs):
        for warning in size_warnings(config.encoding, *parameter_counts(config)):
            found.setdefault(warning, []).append(i)
    return [(f"every point: {w}" if len(points) == len(configs) else
             f"point{'s' * (len(points) > 1)} {', '.join(map(str, points))}: {w}")
            for w, points in found.items()]


def check_caps(body: SweepCreate, cost: SweepEstimate) -> None:
    """Refuse a sweep whose estimate passes the caps its request sets."""
    if body.max_total_frames is not None and cost.total_frames > body.max_total_frames:
        raise LimitExceededError(
            f"the sweep's {cost.runs} runs add up to {cost.total_frames:,} training frames, "
            f"more than this cap of {body.max_total_frames:,}: sweep fewer points or seeds, "
            "or give each run a smaller max_frames", field="max_total_frames")
    if body.max_hours is None:
        return
    if cost.wall_s is None:
        raise InvalidRequestError(
            "cannot be checked: " + "; ".join(cost.warnings) + " (cap max_total_frames "
            "instead, or play one run first)", field="max_hours")
    if cost.wall_s > body.max_hours * 3600:
        raise LimitExceededError(
            f"the sweep would take about {cost.wall_s / 3600:.1f} h here, more than this cap "
            f"of {body.max_hours:g} h", field="max_hours")
