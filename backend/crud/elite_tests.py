"""Tests of elites: one per (run, generation, episodes), created once and read by whoever
scores the run (compare, sweeps, studies), played as a replay.

A test's seeds are derived here, when it is asked for, by the engine's torch-free
``episode_seeds.elite_test_seeds``: ``episodes`` seeds of the run's seed and the generation,
none of them an episode that chose that generation's elite. They are stored on the test's replay,
so that its result never depends on the version that plays it.
"""

from __future__ import annotations

from collections.abc import Iterable

from sqlalchemy import select, tuple_
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from worker.evolution.episode_seeds import elite_test_seeds

from ..exceptions import LimitExceededError, NotFoundError
from ..models import EliteTest, Replay
from ..settings import Settings
from ..status import ReplayStatus
from .results import elite_document, get_elite
from .runs import Admit, get_run

Key = tuple[int, int]  # (run id, generation)


def get_elite_test(session: Session, run_id: int, generation: int, episodes: int
                   ) -> EliteTest | None:
    return session.scalars(select(EliteTest).where(
        EliteTest.run_id == run_id, EliteTest.generation == generation,
        EliteTest.episodes == episodes)).first()


def request_elite_test(session: Session, run_id: int, generation: int | None, episodes: int,
                       settings: Settings, admit: Admit) -> tuple[EliteTest, bool]:
    """The test of ``run_id``'s elite of ``generation`` (default: its latest) on ``episodes``
    episodes, and True when it was created now (its replay is then the caller's to hand to a
    player: ``api_player.hand_out``). Asked twice, or by two requests at once, it is one test."""
    if episodes > settings.max_replay_episodes:
        raise LimitExceededError(f"episodes: at most {settings.max_replay_episodes} test "
                                 "episodes on this server", field="episodes")
    if generation is None:  # (get_elite says which: no such run, or no elite yet)
        generation = get_elite(session, run_id, None).generation
    existing = get_elite_test(session, run_id, generation, episodes)
    if existing is not None:
        return existing, False
    document = elite_document(session, run_id, generation)
    admit(document.config.numerics, "run_id")
    seeds = elite_test_seeds(document.config, generation, episodes)
    replay = Replay(run_id=run_id, status=ReplayStatus.QUEUED, render=False,
                    document=document.model_dump(mode="json"), seeds=seeds)
    test = EliteTest(run_id=run_id, generation=generation, episodes=episodes, replay=replay)
    session.add(test)
    try:
        session.commit()
    except IntegrityError:  # another request created it meanwhile: that one is the test
        session.rollback()
        existing = get_elite_test(session, run_id, generation, episodes)
        if existing is None:
            raise
        return existing, False
    return test, True


def elite_tests(session: Session, keys: Iterable[Key], episodes: int) -> dict[Key, EliteTest]:
    """The stored tests of these (run, generation) pairs on ``episodes`` episodes."""
    wanted = list(set(keys))
    found: dict[Key, EliteTest] = {}
    for start in range(0, len(wanted), 500):  # an IN list of bounded length
        part = wanted[start:start + 500]
        rows = session.scalars(select(EliteTest).where(
            EliteTest.episodes == episodes,
            tuple_(EliteTest.run_id, EliteTest.generation).in_(part)))
        found.update({(t.run_id, t.generation): t for t in rows})
    return found


def run_elite_tests(session: Session, run_id: int) -> list[EliteTest]:
    """Every test of a run's elites, by generation and then episodes."""
    get_run(session, run_id)
    return list(session.scalars(select(EliteTest).where(EliteTest.run_id == run_id)
                                .order_by(EliteTest.generation, EliteTest.episodes)))


def get_elite_test_by_id(session: Session, run_id: int, test_id: int) -> EliteTest:
    test = session.get(EliteTest, test_id)
    if test is None or test.run_id != run_id:
        raise NotFoundError(f"test {test_id} of run {run_id} does not exist", field="test_id")
    return test
