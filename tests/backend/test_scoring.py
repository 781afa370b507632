"""backend.scoring: every run of a comparison scored at one frame budget by a test of its elite
there, never by validation, and told so."""

from __future__ import annotations

import numpy as np
import pytest

from backend.comparison import ComparisonError
from backend.scoring import TOLERANCE, EliteTestOutcome, RunScores, at_budget, scored_generations


def run(run_id: int, frames: list[int], scores: list[float]) -> RunScores:
    return RunScores(run_id, run_id, np.arange(len(frames)), np.asarray(frames),
                     np.asarray(scores, dtype=float))


def done(mean: float, test_id: int = 1) -> EliteTestOutcome:
    return EliteTestOutcome("completed", mean=mean, test_id=test_id)


def scored(groups: dict[str, list[RunScores]], tests: dict[int, EliteTestOutcome],
           at_frames: int | None = None) -> dict:
    return at_budget(groups, scored_generations(groups, at_frames), tests, episodes=30)


def test_runs_that_end_within_the_tolerance_are_scored_by_the_test_of_their_last_generation(
        ) -> None:
    groups = {"a": [run(1, [100, 200], [1, 2])], "b": [run(2, [110, 205], [3, 4])]}
    budget = scored_generations(groups)
    assert budget.at_frames == 200 and budget.generation == {1: 1, 2: 1}
    result = at_budget(groups, budget, {1: done(5.0), 2: done(6.0)}, episodes=30)
    assert result["score"] == "test" and result["test_episodes"] == 30
    assert [r["score"] for r in result["runs"]["a"] + result["runs"]["b"]] == [5.0, 6.0]
    assert result["finals"] == {"a": [5.0], "b": [6.0]}
    assert result["note"] is None and result["pending"] == [] and result["left_out"] == []


def test_a_run_past_the_budget_is_scored_by_the_test_of_its_generation_at_the_budget() -> None:
    # b's HNE-like run used 392 of a 300 budget: its generation at 290 is what 300 bought, and
    # it is that generation's elite that is tested; a's run is still scored by its test.
    groups = {"a": [run(1, [150, 300], [1.0, 2.0])], "b": [run(2, [140, 290, 392], [3, 4, 7])]}
    budget = scored_generations(groups)
    assert budget.generation == {1: 1, 2: 1}
    result = at_budget(groups, budget, {1: done(1.5), 2: done(2.5)}, episodes=30)
    assert result["score"] == "test"
    assert result["runs"]["a"][0] == {
        "run": 1, "seed": 1, "generation": 1, "score": 1.5, "validation": 2.0, "bias": 0.5,
        "test": "completed", "test_id": 1, "frames": 300, "final_frames": 300,
        "unequal": False}
    assert (result["runs"]["b"][0]["score"], result["runs"]["b"][0]["validation"],
            result["runs"]["b"][0]["frames"]) == (2.5, 4.0, 290)
    assert result["finals"] == {"a": [1.5], "b": [2.5]}
    assert "run 2 ran past 300 frames (to 392)" in result["note"]


def test_a_pending_test_gives_no_finals_and_is_named_never_a_validation_score() -> None:
    groups = {"a": [run(1, [100], [1.0]), run(3, [100], [5.0])]}
    result = scored(groups, {1: done(2.0), 3: EliteTestOutcome("running", test_id=2)})
    assert [r["score"] for r in result["runs"]["a"]] == [2.0, None]
    assert [r["validation"] for r in result["runs"]["a"]] == [1.0, 5.0]
    assert result["pending"] == [3] and result["finals"] == {}
    assert "1 test pending (run 3 is still being tested): no verdict" in result["note"]


def test_a_failed_or_unplayable_test_leaves_its_run_out_by_name() -> None:
    groups = {"a": [run(1, [100], [1.0]), run(2, [100], [5.0]), run(3, [100], [4.0])]}
    result = scored(groups, {1: done(2.0), 2: EliteTestOutcome("failed", error="boom"),
                             3: EliteTestOutcome("unplayable", error="no bf16 worker")})
    assert result["pending"] == [] and result["finals"] == {"a": [2.0]}
    assert result["left_out"] == [{"run": 2, "reason": "boom"},
                                  {"run": 3, "reason": "no bf16 worker"}]
    assert "run 2 is left out: boom; run 3 is left out: no bf16 worker" in result["note"]


def test_a_run_without_any_test_outcome_is_left_out_not_dropped_silently() -> None:
    result = scored({"a": [run(1, [100], [1.0])]}, {})
    assert result["left_out"] == [{"run": 1, "reason": "no test was asked for"}]
    assert result["finals"] == {}


def test_a_run_scored_well_short_of_the_budget_is_flagged_unequal() -> None:
    groups = {"a": [run(1, [100, 200], [1, 2]), run(2, [150, 400], [3, 4])]}
    result = scored(groups, {1: done(1.0), 2: done(1.0)})
    assert result["at_frames"] == 200
    assert [r["unequal"] for r in result["runs"]["a"]] == [False, True]
    assert "run 2 is scored more than 5% away from 200 frames" in result["note"]


def test_an_explicit_budget_scores_each_run_at_its_last_generation_within_it() -> None:
    groups = {"a": [run(1, [100, 200, 300], [1, 2, 3])]}
    assert scored_generations(groups, at_frames=200).generation == {1: 1}
    edge = scored_generations({"a": [run(1, [100, 210], [1, 2])]}, at_frames=200)
    assert 200 * (1 + TOLERANCE) >= 210 and edge.generation == {1: 1}


def test_a_budget_before_a_runs_first_generation_is_a_clear_error() -> None:
    with pytest.raises(ComparisonError, match="run 1 has no generation within 50 frames"):
        scored_generations({"a": [run(1, [100, 200], [1, 2])]}, at_frames=50)


def test_runs_with_no_common_frame_count_are_each_scored_at_their_end_and_flagged() -> None:
    # One long generation each (Atari): 100 frames for one run, 300 for the other.
    groups = {"a": [run(1, [100], [1.0])], "b": [run(2, [300], [3.0])]}
    result = scored(groups, {1: done(2.0), 2: done(4.0)})
    assert [r["score"] for r in result["runs"]["a"] + result["runs"]["b"]] == [2.0, 4.0]
    assert [r["unequal"] for r in result["runs"]["a"] + result["runs"]["b"]] == [False, True]
    assert "no frame count is common to every run" in result["note"]


def test_a_stored_generation_number_not_its_position_names_the_elite_tested() -> None:
    # A curve whose generations are not 0..n-1 (a run resumed from a checkpoint of gen 4).
    groups = {"a": [RunScores(1, 1, np.array([4, 5, 6]), np.array([100, 200, 300]),
                              np.array([1.0, 2.0, 3.0]))]}
    assert scored_generations(groups, at_frames=200).generation == {1: 5}
