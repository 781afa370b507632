"""Runs scored at a budget by tests, as compare and sweeps score them: each run's scored
generation picked (``scoring.scored_generations``), the test of its elite there asked for where
it is missing (``request_elite_test``), and every outcome read into scores
(``scoring.at_budget``).

A test asked for here is new work: its replay is returned for the route to hand to a player
(``api_player.hand_out``), so that a comparison schedules the tests it waits on itself and says
how many are pending until they land. A run whose test cannot be asked for (a numerics profile
no worker can play, more episodes than the server allows) is left out with that reason; it
never falls back to another score.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy.orm import Session

from .. import scoring
from ..exceptions import BackendError, LimitExceededError
from ..models import EliteTest, Replay, Run
from ..settings import Settings
from .elite_tests import elite_tests, request_elite_test
from .runs import Admit


def test_episodes(requested: int | None, runs: Sequence[Run], settings: Settings) -> int:
    """How many episodes each run is tested on: as asked, else the most any compared run's
    config tests its final elite on (at most the server's replay limit), else
    ``scoring.DEFAULT_TEST_EPISODES``: one number for every run, so that each score has the
    same precision. A request for more than the server plays is refused, naming the limit."""
    limit = settings.max_replay_episodes
    if requested is not None:
        if requested > limit:
            raise LimitExceededError(f"test_episodes: at most {limit} test episodes a run on "
                                     "this server", field="test_episodes")
        return requested
    configured = [int(run.config.get("test_episodes") or 0) for run in runs]
    return min(max(configured, default=0) or scoring.DEFAULT_TEST_EPISODES, limit)


def outcome(test: EliteTest) -> scoring.EliteTestOutcome:
    """A stored test as the scoring reads it."""
    return scoring.EliteTestOutcome(status=test.replay.status, mean=test.mean,
                                    error=test.replay.error, test_id=test.id)


def scored_at_budget(session: Session, settings: Settings, admit: Admit,
                     records: dict[str, list[scoring.RunScores]], budget: scoring.Budget,
                     episodes: int) -> tuple[dict[str, Any], list[Replay]]:
    """``scoring.at_budget`` of these runs, with the tests it needs asked for; and the
    replays of the tests asked for now (the caller hands each to a player)."""
    keys = [(r.run, budget.generation[r.run]) for runs in records.values() for r in runs]
    stored = elite_tests(session, keys, episodes)
    outcomes: dict[int, scoring.EliteTestOutcome] = {}
    created: list[Replay] = []
    for run_id, generation in keys:
        test = stored.get((run_id, generation))
        if test is None:
            try:
                test, new = request_elite_test(session, run_id, generation, episodes,
                                               settings, admit)
            except BackendError as exc:
                outcomes[run_id] = scoring.EliteTestOutcome(
                    "unplayable", error=f"its test cannot be played: {exc.message}")
                continue
            if new:
                created.append(test.replay)
        outcomes[run_id] = outcome(test)
    return scoring.at_budget(records, budget, outcomes, episodes), created
