"""The chaos schedules' last wait (harness/chaos.py) tells a stuck run from a slow one: CI
judges the fault tests by it, so it must fail on a stall and never on a slow machine."""

from __future__ import annotations

import pytest

from harness.chaos.reading import wait_for_end


class ScriptedRun:
    """A run's (generations_done, status) as the reader would see them, one step a call."""

    def __init__(self, steps: list[tuple[int, str]]) -> None:
        self.steps = steps
        self.calls = 0

    def progress(self) -> tuple[int, str]:
        step = self.steps[min(self.calls, len(self.steps) - 1)]
        self.calls += 1
        return step


def test_a_run_that_stops_storing_generations_fails_naming_where_it_stopped():
    stuck = ScriptedRun([(1, "running"), (2, "running"), (3, "running")])
    with pytest.raises(AssertionError, match=r"no generation stored for \d+ s \(at generation 3; "
                                             r"jobs: \['hne-1-3-evaluate-gather deferred'\]"):
        wait_for_end(stuck, stall_s=0.5, most_s=60,
                      describe=lambda: "jobs: ['hne-1-3-evaluate-gather deferred']")


def test_a_slow_run_that_keeps_storing_generations_is_waited_for_to_its_end():
    # 40 polls of 0.1 s: 4 s in all, longer than the stall limit, but never 1 s without a
    # new generation.
    slow = ScriptedRun([(k // 5, "running") for k in range(40)] + [(8, "completed")])
    wait_for_end(slow, stall_s=1.0, most_s=60, describe=lambda: "")
    assert slow.steps[min(slow.calls - 1, 40)] == (8, "completed")


def test_a_run_that_never_ends_fails_after_the_whole_tail_limit():
    endless = ScriptedRun([(k, "running") for k in range(10_000)])
    with pytest.raises(AssertionError, match="not done after"):
        wait_for_end(endless, stall_s=60, most_s=1.0, describe=lambda: "")
