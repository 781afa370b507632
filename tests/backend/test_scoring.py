"""backend.scoring: every run of a comparison scored at one frame budget, and told so."""

from __future__ import annotations

import numpy as np
import pytest

from backend.comparison import ComparisonError
from backend.scoring import TOLERANCE, RunScores, at_equal_frames


def run(run_id: int, frames: list[int], scores: list[float], test: float | None = None
        ) -> RunScores:
    return RunScores(run_id, run_id, np.asarray(frames), np.asarray(scores, dtype=float), test)


def test_runs_that_end_within_the_tolerance_are_scored_by_their_final_test() -> None:
    result = at_equal_frames({"a": [run(1, [100, 200], [1, 2], test=5.0)],
                              "b": [run(2, [110, 205], [3, 4], test=6.0)]})
    assert result["at_frames"] == 200 and result["score"] == "test"
    assert [r["score"] for r in result["runs"]["a"] + result["runs"]["b"]] == [5.0, 6.0]
    assert result["note"] is None


def test_a_run_past_the_budget_makes_every_run_scored_by_validation_at_the_budget() -> None:
    # b's HNE-like run used 392 of a 300 budget: its generation at 290 is what 300 bought.
    result = at_equal_frames({"a": [run(1, [150, 300], [1.0, 2.0], test=9.0)],
                              "b": [run(2, [140, 290, 392], [3.0, 4.0, 7.0], test=8.0)]})
    assert result["score"] == "validation"
    assert result["runs"]["a"][0] | {"test_score": None} == {
        "run": 1, "seed": 1, "score": 2.0, "frames": 300, "final_frames": 300,
        "test_score": None, "unequal": False}
    assert (result["runs"]["b"][0]["score"], result["runs"]["b"][0]["frames"]) == (4.0, 290)
    assert "run 2 ran past 300 frames (to 392)" in result["note"]
    assert "validation mean" in result["note"]


def test_a_run_without_a_test_yet_is_named_and_nothing_is_scored_by_test() -> None:
    result = at_equal_frames({"a": [run(1, [100], [1.0], test=2.0), run(3, [100], [5.0])]})
    assert result["score"] == "validation"
    assert [r["score"] for r in result["runs"]["a"]] == [1.0, 5.0]
    assert "run 3 has no final test yet" in result["note"]


def test_a_run_scored_well_short_of_the_budget_is_flagged_unequal() -> None:
    result = at_equal_frames({"a": [run(1, [100, 200], [1, 2], test=1.0),
                                    run(2, [150, 400], [3, 4], test=1.0)]})
    assert result["at_frames"] == 200
    assert [r["unequal"] for r in result["runs"]["a"]] == [False, True]
    assert "run 2 is scored more than 5% away from 200 frames" in result["note"]


def test_an_explicit_budget_scores_each_run_at_its_last_generation_within_it() -> None:
    result = at_equal_frames({"a": [run(1, [100, 200, 300], [1, 2, 3], test=9.0)]},
                             at_frames=200)
    assert (result["runs"]["a"][0]["frames"], result["runs"]["a"][0]["score"]) == (200, 2.0)
    edge = at_equal_frames({"a": [run(1, [100, 210], [1, 2], test=9.0)]}, at_frames=200)
    assert 200 * (1 + TOLERANCE) >= 210 and edge["score"] == "test"


def test_a_budget_before_a_runs_first_generation_is_a_clear_error() -> None:
    with pytest.raises(ComparisonError, match="run 1 has no generation within 50 frames"):
        at_equal_frames({"a": [run(1, [100, 200], [1, 2])]}, at_frames=50)


def test_runs_with_no_common_frame_count_are_each_scored_at_their_end_and_flagged() -> None:
    # One long generation each (Atari): 100 frames for one run, 300 for the other.
    result = at_equal_frames({"a": [run(1, [100], [1.0], test=2.0)],
                              "b": [run(2, [300], [3.0], test=4.0)]})
    assert result["score"] == "test"
    assert [r["score"] for r in result["runs"]["a"] + result["runs"]["b"]] == [2.0, 4.0]
    assert [r["unequal"] for r in result["runs"]["a"] + result["runs"]["b"]] == [False, True]
    assert "no frame count is common to every run" in result["note"]
