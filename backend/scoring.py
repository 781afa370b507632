"""Which score each run brings to a comparison: a test of its elite at one frame budget.

**The budget.** A run stops after the first generation that reaches its ``max_frames``, so it
overshoots by up to a generation, and a generation's frames depend on how long its episodes
last: in the BipedalWalker study HNE's runs used on average 392k frames of a 300k budget (+36%)
while DNE's stopped near 300k. Final scores then compare unequal budgets. Here the budget of a
comparison is one frame count (by default the fewest frames any compared run used), and each run
is scored at its *scored generation*: its last generation within ``TOLERANCE`` above it.

**The score is a test.** Generation g's elite is the best of C candidates on g's validation
episodes, so its validation mean is biased upwards (the winner's curse), and by an amount that
differs between arms: in the LunarLander parity study validation exceeded the final test by
7.6 points for DNE and 33.9 for HNE-absolute. Scoring by validation whenever one run overshot
(as this module did before) let a bias of ~19 points sit inside a ±27 equivalence margin. So
every run is scored by the mean of a test of its scored generation's elite: ``episodes``
episodes on seeds no selection saw (worker/evolution/episode_seeds.py), stored per (run,
generation, episodes) and played on the queue (backend/crud/elite_tests.py). There is no
fallback: until every test has landed the comparison says which are pending and gives no
verdict; a run whose test cannot be played is left out, named, with the reason. The
validation mean stays beside each test as a descriptive number, with their difference (the
bias it carries).

Two steps, both pure: ``scored_generations`` picks each run's generation (what must be
tested), ``at_budget`` reads the tests' outcomes into scores. Nothing stored changes, so runs
stored before this rule existed are compared by it too: their elites replay exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .comparison import ComparisonError

TOLERANCE = 0.05
"""How far past (or short of) the budget a run's scored generation may be and still count as
scored at equal frames: 5%, smaller than the spread of the lab's per-generation frame counts."""

DEFAULT_TEST_EPISODES = 30
"""Test episodes per run when neither the request nor any compared run's config says how many
(``test_episodes``): the lab's studies test on 30 or 100."""


@dataclass(frozen=True, eq=False)
class RunScores:
    """One run as a comparison sees it (compared by identity: its arrays have no equality)."""

    run: int
    seed: int
    generations: np.ndarray
    """The generation of each stored point (increasing)."""
    frames: np.ndarray
    """Training frames used after each generation (strictly increasing)."""
    scores: np.ndarray
    """The elite's validation mean after each generation."""


@dataclass(frozen=True)
class EliteTestOutcome:
    """Where a run's test at its scored generation stands."""

    status: str
    """'queued', 'running', 'completed', 'failed' (a replay's), or 'unplayable': it could not
    be asked for (``error`` says why)."""
    mean: float | None = None
    error: str | None = None
    test_id: int | None = None


@dataclass(frozen=True)
class Budget:
    """Each run's scored generation at one frame budget, and what the choice had to say."""

    at_frames: int
    index: dict[int, int]
    """Run id → the index of its scored generation in its curve."""
    generation: dict[int, int]
    """Run id → its scored generation."""
    unequal: frozenset[int]
    """Runs scored more than ``TOLERANCE`` away from the budget."""
    notes: tuple[str, ...]


def _ids(runs: list[int]) -> str:
    return ", ".join(str(r) for r in runs)


def _plural(runs: list[int], one: str, many: str) -> str:
    return f"run{'s' * (len(runs) > 1)} {_ids(runs)} {many if len(runs) > 1 else one}"


def scored_generations(runs_by_group: dict[str, list[RunScores]], at_frames: int | None = None
                       ) -> Budget:
    """Each run's last generation within ``TOLERANCE`` above the budget (``at_frames``, or
    the fewest frames any run used). Raises ComparisonError for no runs, or for a requested
    budget that a run has no generation within."""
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
    index = {r.run: int(np.searchsorted(r.frames, limit, side="right")) - 1 for r in every}
    past = [r for r in every if index[r.run] < r.frames.size - 1]
    if past:
        notes.append(f"run{'s' * (len(past) > 1)} {_ids([r.run for r in past])} ran past "
                     f"{budget:,} frames (to "
                     f"{max(int(r.frames[-1]) for r in past):,}) and "
                     f"{'are' if len(past) > 1 else 'is'} scored at an earlier generation")
    short = [r.run for r in every if not (budget * (1 - TOLERANCE) <= r.frames[index[r.run]]
                                          <= budget * (1 + TOLERANCE))]
    if short:
        notes.append(f"{_plural(short, 'is', 'are')} scored more than {TOLERANCE:.0%} away "
                     f"from {budget:,} frames: compared at unequal frames")
    return Budget(at_frames=budget, index=index,
                  generation={r.run: int(r.generations[index[r.run]]) for r in every},
                  unequal=frozenset(short), notes=tuple(notes))


def at_budget(runs_by_group: dict[str, list[RunScores]], budget: Budget,
              tests: dict[int, EliteTestOutcome], episodes: int) -> dict[str, Any]:
    """Every run's score at the budget: the mean of its test (``tests``, by run id).

    Returns ``{"at_frames", "tolerance", "score": "test", "test_episodes", "runs": {group:
    [{"run", "seed", "generation", "score", "validation", "bias", "test", "test_id",
    "frames", "final_frames", "unequal"}]}, "pending", "left_out", "finals", "note"}``.
    ``score`` is the test's mean (None until it lands), ``validation`` the elite's validation
    mean there and ``bias`` validation − test. ``pending``: the runs whose test has not landed
    (no verdict until it is empty); ``left_out``: ``{"run", "reason"}`` of each run whose test
    failed or cannot be played; ``finals``: the tested scores by group, what a verdict is
    computed on (empty while any test is pending).
    """
    rows: dict[str, list[dict[str, Any]]] = {}
    pending, left_out = [], []
    for name, runs in runs_by_group.items():
        rows[name] = []
        for r in runs:
            test = tests.get(r.run) or EliteTestOutcome("unplayable", error="no test was asked for")
            i = budget.index[r.run]
            validation = float(r.scores[i])
            score = test.mean if test.status == "completed" else None
            if test.status in ("queued", "running"):
                pending.append(r.run)
            elif score is None:
                left_out.append({"run": r.run, "reason": test.error or f"its test {test.status}"})
            rows[name].append({
                "run": r.run, "seed": r.seed, "generation": budget.generation[r.run],
                "score": score, "validation": validation,
                "bias": None if score is None else validation - score,
                "test": test.status, "test_id": test.test_id,
                "frames": int(r.frames[i]), "final_frames": int(r.frames[-1]),
                "unequal": r.run in budget.unequal})
    notes = list(budget.notes)
    if pending:
        notes.append(f"{len(pending)} test{'s' * (len(pending) > 1)} pending "
                     f"({_plural(pending, 'is', 'are')} still being tested): no verdict until "
                     "every run's test has landed")
    if left_out:
        notes.append("; ".join(f"run {o['run']} is left out: {o['reason']}" for o in left_out))
    finals = {} if pending else {
        name: [row["score"] for row in group if row["score"] is not None]
        for name, group in rows.items()}
    return {"at_frames": budget.at_frames, "tolerance": TOLERANCE, "score": "test",
            "test_episodes": episodes, "runs": rows, "pending": pending,
            "left_out": left_out, "finals": {k: v for k, v in finals.items() if v},
            "note": "; ".join(notes) or None}
