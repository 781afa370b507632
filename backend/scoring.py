"""Which score each run brings to a comparison: every run scored at one frame count.

A run stops after the first generation that reaches its ``max_frames``, so it overshoots by up
to a generation, and a generation's frames depend on how long its episodes last: in the
BipedalWalker study HNE's runs used on average 392k frames of a 300k budget (+36%) while DNE's
stopped near 300k. Final scores then compare unequal budgets. Here the budget of a comparison
is one frame count (by default the fewest frames any compared run used), and each run is scored
at its last generation within ``TOLERANCE`` above it.

The score is the final test's mean when every run's scored generation is its last and was
tested; otherwise every run is scored alike by its elite's validation mean at that generation
(a test is only played on a run's final elite, and mixing test and validation scores would
compare differently selected numbers). Either way the result says which, and names the runs
that forced it and the runs scored at fewer frames than the budget. Nothing stored changes, so
runs stored before this rule existed are compared by it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .comparison import ComparisonError

TOLERANCE = 0.05
"""How far past (or short of) the budget a run's scored generation may be and still count as
scored at equal frames: 5%, smaller than the spread of the lab's per-generation frame counts."""

ScoreKind = Literal["test", "validation"]


@dataclass(frozen=True, eq=False)
class RunScores:
    """One run as a comparison sees it (compared by identity: its arrays have no equality)."""

    run: int
    seed: int
    frames: np.ndarray
    """Training frames used after each generation (strictly increasing)."""
    scores: np.ndarray
    """The elite's validation mean after each generation."""
    test_score: float | None
    """The final elite's test mean, once the run has finished and been tested."""


def _ids(runs: list[RunScores]) -> str:
    return ", ".join(str(r.run) for r in runs)


def at_equal_frames(runs_by_group: dict[str, list[RunScores]], at_frames: int | None = None
                    ) -> dict[str, Any]:
    """Each run's score at the comparison's budget, per group, and how it was chosen.

    Returns ``{"at_frames", "tolerance", "score": "test" | "validation", "runs": {group:
    [{"run", "seed", "score", "frames", "final_frames", "test_score", "unequal"}]},
    "note"}``; ``unequal`` marks a run scored more than ``TOLERANCE`` away from the budget (its
    generations are coarser than that, it stopped early, or no frame count is common to every
    run: then each is scored at its end). Raises ComparisonError for a requested budget that a
    run has no generation within.
    """
    every = [run for runs in runs_by_group.values() for run in runs]
    if not every:
        raise ComparisonError("no runs to compare")
    budget = int(min(run.frames[-1] for run in every)) if at_frames is None else at_frames
    limit = math.floor(budget * (1 + TOLERANCE))
    late = [r for r in every if r.frames[0] > limit]
    notes = []
    if late and at_frames is not None:
        raise ComparisonError(
            f"run {late[0].run} has no generation within {budget:,} frames (+{TOLERANCE:.0%}): "
            f"its first ended at {int(late[0].frames[0]):,}")
    if late:  # a few long generations each (Atari): no frame count is common to every run
        notes.append(f"no frame count is common to every run (run {late[0].run}'s first "
                     f"generation ended at {int(late[0].frames[0]):,} frames, after another run "
                     f"had finished at {budget:,}): each run is scored at its end")
        limit = max(int(r.frames[-1]) for r in every)
    chosen = {r.run: int(np.searchsorted(r.frames, limit, side="right")) - 1 for r in every}
    past = [r for r in every if chosen[r.run] < r.frames.size - 1]
    untested = [r for r in every if r not in past and r.test_score is None]
    kind: ScoreKind = "validation" if past or untested else "test"
    short = [r for r in every if r.frames[chosen[r.run]] < budget * (1 - TOLERANCE)
             or r.frames[chosen[r.run]] > budget * (1 + TOLERANCE)]
    if past:
        notes.append(f"run{'s' * (len(past) > 1)} {_ids(past)} ran past {budget:,} frames "
                     f"(to {max(int(r.frames[-1]) for r in past):,})")
    if untested:
        notes.append(f"run{'s' * (len(untested) > 1)} {_ids(untested)} "
                     f"{'have' if len(untested) > 1 else 'has'} no final test yet")
    if kind == "validation":
        notes[-1] += (": every run is scored by its elite's validation mean at its last "
                      "generation within the budget, not by a final test")
    if short:
        notes.append(f"run{'s' * (len(short) > 1)} {_ids(short)} "
                     f"{'are' if len(short) > 1 else 'is'} scored more than {TOLERANCE:.0%} "
                     f"away from {budget:,} frames: compared at unequal frames")
    return {
        "at_frames": budget, "tolerance": TOLERANCE, "score": kind,
        "runs": {name: [{
            "run": r.run, "seed": r.seed,
            "score": float(r.test_score if kind == "test" else r.scores[chosen[r.run]]),
            "frames": int(r.frames[chosen[r.run]]), "final_frames": int(r.frames[-1]),
            "test_score": r.test_score, "unequal": r in short,
        } for r in runs] for name, runs in runs_by_group.items()},
        "note": "; ".join(notes) or None,
    }
