"""The harness's waits fail on what they waited for, never silently: a test that gives up
names the condition and the state it found, so a failure on CI can be read without a rerun."""

from __future__ import annotations

import pytest

from harness.processes import wait_for


def test_a_wait_that_gives_up_names_its_predicate_and_its_last_value():
    runs = {"status": "running"}
    with pytest.raises(AssertionError, match=r"timed out after 0.2 s waiting for `wait_for\("
                                             r"lambda: runs\[\"status\"\] == \"completed\".*"
                                             r"\(test_processes.py:\d+\) \(last value False\)"):
        wait_for(lambda: runs["status"] == "completed", timeout=0.2, every=0.05)


def test_a_wait_says_what_it_waited_for_and_describes_what_it_found():
    with pytest.raises(AssertionError, match=r"waiting for the run's end \(last value None; "
                                             r"found: 3 jobs queued\)"):
        wait_for(lambda: None, timeout=0.1, every=0.05, what="the run's end",
                 describe=lambda: "3 jobs queued")


def test_a_wait_returns_the_first_truthy_value_at_once():
    calls = iter([0, "", "ready", "later"])
    assert wait_for(lambda: next(calls), timeout=5, every=0.01) == "ready"
