"""backend/status.py: the run state machine's legal moves, and the errors for the others."""

from __future__ import annotations

import pytest

from backend.exceptions import InvalidTransitionError
from backend.status import FINISHED, TRANSITIONS, RunStatus, check_transition


def test_a_run_moves_forward_through_its_lifecycle():
    assert check_transition("queued", RunStatus.RUNNING) == RunStatus.RUNNING
    assert check_transition("running", RunStatus.PAUSED) == RunStatus.PAUSED
    assert check_transition("paused", RunStatus.QUEUED) == RunStatus.QUEUED
    assert check_transition("running", RunStatus.COMPLETED) == RunStatus.COMPLETED


@pytest.mark.parametrize("finished", sorted(FINISHED))
def test_a_finished_run_never_moves_again(finished):
    assert TRANSITIONS[finished] == frozenset()
    for target in RunStatus:
        with pytest.raises(InvalidTransitionError) as error:
            check_transition(finished, target)
        assert error.value.field == "status" and "it is finished" in str(error.value)


def test_an_illegal_move_names_the_moves_allowed():
    with pytest.raises(InvalidTransitionError) as error:
        check_transition("paused", RunStatus.COMPLETED)
    assert "a paused run cannot become completed (allowed: cancelled, queued)" in str(error.value)


def test_every_status_has_its_moves_and_only_finished_ones_have_none():
    assert set(TRANSITIONS) == set(RunStatus)
    assert {s for s, moves in TRANSITIONS.items() if not moves} == FINISHED
