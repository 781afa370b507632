"""A sweep's points as its page shows them: each run's score, each point's mean and
t-interval, and the best point, scored as compare scores groups.

Only completed runs are scored, all at one frame budget (the fewest frames a completed run
used; a sweep gives every run the same budget, so this is its budget unless a point stops
early) by a test of the elite there (``tested_scores``: asked for when missing), each point's
interval is compare's (Student's t, DESIGN.md
§4), and a point of one scored run has a mean but no interval.

The best point is the highest mean of many: that choice is biased upwards (the winner's
curse; with 27 points of equal truth the highest of 27 means lies about two standard errors
above it), so its interval is not a confirmation. The note says so, and what to do: run the
chosen point again on fresh seeds and compare."""

from __future__ import annotations

from typing import Any

from .. import comparison, scoring
from ..models import Replay, Run, Sweep
from ..power import MIN_RUNS_FOR_TEST
from ..settings import Settings
from ..status import RunStatus
from .results import elite_curve
from .runs import Admit
from .sweeps import sweep_runs
from .tested_scores import scored_at_budget, test_episodes

BEST_NOTE = ("the highest of {k} point means: chosen after looking, so its mean and interval "
             "are biased upwards (the winner's curse). Confirm it by running this point again "
             "on fresh seeds and comparing it with the runner-up.")


def _scores(session, runs: list[Run], settings: Settings, admit: Admit
            ) -> tuple[dict[int, float], dict[str, Any], list[Replay]]:
    completed = [r for r in runs if r.status == RunStatus.COMPLETED]
    records = {}
    for run in completed:
        generations, frames, curve = elite_curve(session, run.id)
        if len(frames):
            records.setdefault(str(run.sweep_point), []).append(
                scoring.RunScores(run.id, run.seed, generations, frames, curve))
    if not records:
        return {}, {"score": None, "at_frames": None, "test_episodes": None, "pending": [],
                    "left_out": [], "note": None}, []
    episodes = test_episodes(None, completed, settings)
    scored, asked = scored_at_budget(session, settings, admit, records,
                                     scoring.scored_generations(records), episodes)
    by_run = {r["run"]: r["score"] for group in scored["runs"].values() for r in group
              if r["score"] is not None}
    return by_run, {key: scored[key] for key in (
        "score", "at_frames", "test_episodes", "pending", "left_out", "note")}, asked


def sweep_points(session, sweep: Sweep, settings: Settings, admit: Admit
                 ) -> tuple[dict[str, Any], list[Replay]]:
    """``{"points", "scoring", "best"}`` as SweepPublic has them, and the replays of the tests
    asked for now (the caller hands each to a player). No best point while a test is
    pending: the choice would be made on some runs' scores only."""
    runs = list(sweep_runs(session, sweep.id))
    by_run, scored, asked = _scores(session, runs, settings, admit)
    points = []
    for point in sweep.points:
        mine = [r for r in runs if r.sweep_point == point["index"]]
        values = [by_run[r.id] for r in mine if r.id in by_run]
        summary = comparison.group_summary(values) if values else {
            "n": 0, "mean": None, "std": None, "ci_low": None, "ci_high": None}
        points.append({**point, **summary, "runs": [
            {"id": r.id, "seed": r.seed, "status": r.status, "frames_total": r.frames_total,
             "generations_done": r.generations_done, "score": by_run.get(r.id)}
            for r in mine]})
    ranked = [p for p in points if p["n"] >= MIN_RUNS_FOR_TEST and p["mean"] is not None]
    best = None
    if ranked and not scored["pending"]:
        top = max(ranked, key=lambda p: p["mean"])
        best = {"index": top["index"], "mean": top["mean"], "ci_low": top["ci_low"],
                "ci_high": top["ci_high"], "note": BEST_NOTE.format(k=len(ranked))}
    scored.update(ci_level=comparison.DEFAULT_CI_LEVEL,
                  ci_method_text=comparison.CI_METHOD_TEXT)
    return {"points": points, "scoring": scored, "best": best}, asked
