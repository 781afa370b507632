"""Learning curves of groups of runs on one frame grid, with the t-interval band of each group's
mean (backend/comparison.t_interval: valid at the lab's few seeds).

A run's learning curve is its elite's validation mean per generation, indexed by the training
frames used so far. Runs are compared at equal frames, not generations: frames are the budget,
and generations of different population sizes or episode lengths cost different amounts.
Pure numpy, no web or database imports; every dict returned is plain JSON.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .comparison import (
    CI_METHOD,
    CI_METHOD_TEXT,
    DEFAULT_CI_LEVEL,
    MIN_RUNS_FOR_TEST,
    ComparisonError,
    t_interval,
)

Curve = tuple[np.ndarray, np.ndarray]
"""One run's learning curve: (frames, scores), equal lengths, frames strictly increasing."""

DEFAULT_GRID_POINTS = 200
"""Grid points for curves: smooth enough to plot, small enough to send for many groups."""


def _checked_curve(frames: np.ndarray, scores: np.ndarray) -> Curve:
    """The curve as 1-D float arrays, or ComparisonError saying what is wrong with it."""
    frames = np.asarray(frames, dtype=np.float64)
    scores = np.asarray(scores, dtype=np.float64)
    if frames.ndim != 1 or scores.ndim != 1 or frames.shape != scores.shape:
        raise ComparisonError("a curve needs 1-D frames and scores of equal length")
    if frames.size == 0:
        raise ComparisonError("a curve needs at least one point")
    if not (np.all(np.isfinite(frames)) and np.all(np.isfinite(scores))):
        raise ComparisonError("a curve's frames and scores must be finite")
    if np.any(np.diff(frames) <= 0):
        raise ComparisonError("a curve's frames must be strictly increasing")
    return frames, scores


def frames_grid(curves: list[Curve], points: int = DEFAULT_GRID_POINTS) -> np.ndarray:
    """A common grid of whole frame counts (int64), linearly spaced over the range every run
    covers: from the largest first frame to the smallest last frame, since outside it some run
    has no elite yet or has stopped, and a mean over the rest would silently change which runs
    it averages. Rounding duplicates are dropped, so the grid strictly increases and may be
    shorter than ``points``. Raises ComparisonError for no curves, ``points`` < 1, or no
    common range."""
    if points < 1:
        raise ComparisonError(f"points must be at least 1, not {points}")
    if not curves:
        raise ComparisonError("no runs to compare")
    checked = [_checked_curve(frames, scores) for frames, scores in curves]
    start = max(frames[0] for frames, _ in checked)
    stop = min(frames[-1] for frames, _ in checked)
    if start > stop:
        raise ComparisonError(
            f"the runs share no common frame range: one starts at {start:.0f} frames, "
            f"after another ends at {stop:.0f}"
        )
    return np.unique(np.rint(np.linspace(start, stop, points)).astype(np.int64))


def resample(frames: np.ndarray, scores: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The curve's score at each grid value: that of its last point at or before it.

    A step function, because at that many frames the known elite is the one from the last
    finished generation; interpolating would invent elites between generations, a running
    maximum would hide that a later elite can validate worse. Grid values past the last point
    keep the last score; one before the first point raises ComparisonError.
    """
    frames, scores = _checked_curve(frames, scores)
    grid = np.asarray(grid)
    if grid.size and np.min(grid) < frames[0]:
        raise ComparisonError(
            f"grid starts at {np.min(grid)} frames, before the curve's first point "
            f"at {frames[0]:.0f}"
        )
    return scores[np.searchsorted(frames, grid, side="right") - 1]


def _plain(values: np.ndarray) -> list[float | None]:
    """Floats for JSON: an interval end that overflowed (scores near 1e308) is None."""
    return [float(v) if np.isfinite(v) else None for v in values]


def group_curves(runs_by_group: dict[str, list[Curve]], points: int = DEFAULT_GRID_POINTS
                 ) -> dict[str, Any]:
    """Mean learning curve and its t-interval band per group, all on one frame grid.

    Returns ``{"frames": [int], "ci_level", "ci_method", "ci_method_text", "groups": {name:
    {"runs", "mean", "ci_low", "ci_high"}}}``, groups in sorted order; a one-run group has its
    curve as the mean and null bands (an interval needs two runs). Raises ComparisonError for
    an empty group (naming it) or when the runs share no range.
    """
    for name, runs in runs_by_group.items():
        if not runs:
            raise ComparisonError(f"group {name!r} has no runs")
    grid = frames_grid([run for runs in runs_by_group.values() for run in runs], points)
    groups: dict[str, dict[str, Any]] = {}
    for name in sorted(runs_by_group):
        table = np.stack([resample(f, s, grid) for f, s in runs_by_group[name]])
        single = table.shape[0] < MIN_RUNS_FOR_TEST
        low, high = (None, None) if single else t_interval(table)
        groups[name] = {"runs": table.shape[0], "mean": table.mean(axis=0).tolist(),
                        "ci_low": None if single else _plain(low),
                        "ci_high": None if single else _plain(high)}
    return {"frames": grid.tolist(), "ci_level": DEFAULT_CI_LEVEL, "ci_method": CI_METHOD,
            "ci_method_text": CI_METHOD_TEXT, "groups": groups}
