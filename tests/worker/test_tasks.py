"""The job functions called in this process, against a real Redis and a SQLite file."""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient
from redis import Redis
from rq.exceptions import NoSuchJobError
from rq.job import Job, JobStatus
from sqlalchemy import text

from backend import crud
from backend.main import create_app
from backend.queue import alive_key, gone_key, replay_job_id
from backend.schemas import ReplayCreate
from backend.settings import Settings
from harness.processes import redis_server
from tests.backend.factories import dead_api_player, evolve_into
from worker import phases, reconciling, tasks
from worker.context import WorkerContext
from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.evolution.evaluation import Evaluator

CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 2,
          "elite_candidates": 2, "validation_episodes": 2, "max_generations": 2,
          "chunk_size": 4}


def _first_chunk(ctx, run_id: int) -> list:
    tasks.start_run(run_id)
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0) == "stored"
    with ctx.sessions() as session:
        return crud.stored_chunks(session, run_id, 0, "evaluate")[0].returns


def _expected_first_chunk(config: dict) -> list:
    """The same chunk evaluated by the engine alone: what any worker must store."""
    run_config = RunConfig.model_validate(config)
    algorithm = build_algorithm(run_config)
    part = algorithm.ask(algorithm.init()).chunks(run_config.chunk_size)[0]
    return Evaluator(run_config).evaluate(part.genomes, part.seeds).returns


@contextmanager
def _system(tmp_path) -> Iterator[tuple[TestClient, WorkerContext]]:
    """The API on a SQLite file with no queue (the test runs the jobs) and a worker context on
    a real Redis beside it."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        app = create_app(Settings(database_url=database_url))
        with TestClient(app) as client:
            yield client, tasks.configure(Settings(database_url=database_url,
                                                   redis_url=redis_url),
                                          Redis.from_url(redis_url))


def test_a_new_run_reusing_a_deleted_runs_id_is_not_served_the_old_runs_phase(tmp_path):
    with _system(tmp_path) as (client, ctx):
        old = client.post("/api/v1/runs", json={"config": {**CONFIG, "seed": 1}}).json()
        old_returns = _first_chunk(ctx, old["id"])  # the worker now holds its phase
        assert client.delete(f"/api/v1/runs/{old['id']}").status_code == 204
        new = client.post("/api/v1/runs", json={"config": {**CONFIG, "seed": 2}}).json()
        # Ids are never handed out twice now (migration 0012), but a database upgraded
        # after it had reused one, or restored from a backup, still holds such a run:
        # give the new run the deleted one's id, as SQLite did before.
        with client.app.state.sessions() as session:
            session.execute(text("UPDATE runs SET id = :old WHERE id = :new"),
                            {"old": old["id"], "new": new["id"]})
            session.commit()
        new_returns = _first_chunk(ctx, old["id"])
    assert new_returns == _expected_first_chunk(new["config"]) != old_returns


DERIVED = {"policy_kind"}  # RunConfig.policy_kind: from policy.kind and env.id


class _Recording:
    """A config stand-in that records which fields are read."""

    def __init__(self, config: RunConfig, read: set[str]) -> None:
        self._config, self._read = config, read

    def __getattr__(self, name: str):
        self._read.add(name)
        return getattr(self._config, name)


def test_evaluators_read_only_the_fields_their_sharing_key_holds():
    from tests.factories import make_config, make_genome

    for config, target in ((make_config(), "theta"), (make_config(encoding="hyper"), "z")):
        read: set[str] = set()
        evaluator = Evaluator(_Recording(config, read))
        genome = make_genome(3, mutations=2, target=target)
        evaluator.evaluate([genome], [[1, 2]])
        evaluator.diagnostics(genome, with_direct_init=True)
        read -= DERIVED  # properties computed from fields the key holds
        assert read <= tasks.EVALUATION_FIELDS, read - tasks.EVALUATION_FIELDS


def test_runs_that_differ_only_in_seed_or_budget_share_one_evaluator(tmp_path):
    from tests.factories import make_config

    with redis_server(tmp_path) as redis_url:
        ctx = tasks.configure(Settings(database_url=f"sqlite:///{tmp_path / 'x.db'}",
                                       redis_url=redis_url), Redis.from_url(redis_url))
        base = make_config()
        shared = ctx.evaluator(base)
        assert ctx.evaluator(base.with_overrides({"seed": 9, "population_size": 40,
                                                  "sigma": 0.2})) is shared
        assert ctx.evaluator(base.with_overrides({"encoding": "hyper"})) is not shared
        assert ctx.evaluator(base.with_overrides({"env": {"id": "Acrobot-v1"}})) is not shared


@pytest.fixture
def started_run(tmp_path):
    """A run started on a real Redis (its first phase's chunks enqueued), with the jobs left
    for the test to run or break: (worker context, run id)."""
    with _system(tmp_path) as (client, ctx):
        run_id = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
        tasks.start_run(run_id)  # enqueues chunk0 and chunk1
        yield ctx, run_id


def _job(ctx, run_id: int, part: str) -> Job | None:
    try:
        return Job.fetch(tasks.job_id(run_id, 0, "evaluate", part), connection=ctx.connection)
    except NoSuchJobError:
        return None


def test_the_job_that_stores_a_phases_last_chunk_enqueues_its_gather(started_run):
    """Not an RQ dependency: RQ reads every dependency's status each time one finishes,
    O(chunks²) a phase (worker/reconciling.py)."""
    ctx, run_id = started_run
    assert _job(ctx, run_id, "gather") is None
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 1) == "stored"
    assert _job(ctx, run_id, "gather") is None
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0) == "stored"
    assert _job(ctx, run_id, "gather").get_status(refresh=True) == JobStatus.QUEUED
    assert ctx.queue().job_ids[-1] == tasks.job_id(run_id, 0, "evaluate", "gather")
    # Played again (a duplicate), the last chunk does not enqueue a second gather.
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0) == "duplicate dropped"
    assert ctx.queue().job_ids.count(tasks.job_id(run_id, 0, "evaluate", "gather")) == 1


def test_a_gather_lost_after_the_last_chunk_was_stored_is_enqueued_by_the_reconciler(
        started_run):
    """The last chunk's worker killed between its commit and its enqueue, or Redis emptied
    then: every chunk is stored, and no gather exists."""
    ctx, run_id = started_run
    for k in (0, 1):
        assert tasks.evaluate_chunk(run_id, 0, "evaluate", k) == "stored"
    _job(ctx, run_id, "gather").delete()
    actions = tasks.reconcile()
    assert f"run {run_id}: enqueued evaluate 0: the gather (every chunk is stored)" in actions
    assert tasks.reconcile() == [f"run {run_id}: evaluate 0: all 0 pending job(s) alive"]
    assert tasks.gather(run_id, 0, "evaluate").startswith("enqueued validate 0")


def test_a_gather_an_older_version_left_deferred_on_its_chunks_is_renewed(started_run):
    """Gathers were once RQ dependents of their chunks. One still deferred in a Redis that
    outlived an upgrade, its chunks' worker killed before telling RQ, would wait for ever."""
    ctx, run_id = started_run
    chunks = [_job(ctx, run_id, f"chunk{k}") for k in (0, 1)]
    ctx.queue().enqueue_call("worker.tasks.gather", args=(run_id, 0, "evaluate"),
                             job_id=tasks.job_id(run_id, 0, "evaluate", "gather"),
                             depends_on=chunks)
    assert _job(ctx, run_id, "gather").get_status(refresh=True) == JobStatus.DEFERRED
    for k in (0, 1):  # stored by a worker killed before reporting to RQ
        assert tasks.evaluate_chunk(run_id, 0, "evaluate", k) == "stored"
    assert _job(ctx, run_id, "gather").get_status(refresh=True) == JobStatus.QUEUED
    assert not _job(ctx, run_id, "gather").dependency_ids


def test_a_chunk_stored_while_the_reconciler_looked_at_it_is_not_enqueued_again(
        started_run, monkeypatch):
    """Its job is finished (not live) by the time it is looked at, but its result was not
    stored when the reconciler read which chunks are: read again, it is not lost. At 1,250
    chunks a reconcile takes seconds, and re-enqueued a few finished chunks every round."""
    ctx, run_id = started_run
    real = reconciling.live_many

    def chunk_finishes_meanwhile(job_ids, connection):
        if tasks.job_id(run_id, 0, "evaluate", "chunk0") in job_ids:
            assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0) == "stored"
            _job(ctx, run_id, "chunk0").set_status(JobStatus.FINISHED)
        return real(job_ids, connection)

    monkeypatch.setattr(reconciling, "live_many", chunk_finishes_meanwhile)
    assert tasks.reconcile() == [f"run {run_id}: evaluate 0: all 2 pending job(s) alive"]
    assert ctx.queue().job_ids == [tasks.job_id(run_id, 0, "evaluate", f"chunk{k}")
                                   for k in (0, 1)]  # as start_run left it: nothing renewed


def test_a_phase_is_parsed_once_per_worker_for_its_chunks_the_reconciler_and_its_gather(
        started_run, monkeypatch):
    """A state holds every genome's seed list: parsing it for each job and every reconcile
    cost a MinAtar study's workers more than its episodes (worker/phases.py)."""
    ctx, run_id = started_run
    parsed = []
    real = phases.build_algorithm
    monkeypatch.setattr(phases, "build_algorithm",
                        lambda config, **kw: parsed.append(1) or real(config, **kw))
    for k in (0, 1):  # parsed when start_run enqueued the phase
        assert tasks.evaluate_chunk(run_id, 0, "evaluate", k) == "stored"
    assert any(a.startswith(f"run {run_id}: evaluate 0") for a in tasks.reconcile())
    assert tasks.gather(run_id, 0, "evaluate").startswith("enqueued validate 0")
    assert parsed == []  # the gather kept the state it stored as the next phase
    assert tasks.evaluate_chunk(run_id, 0, "evaluate", 0).startswith("stale")
    ctx.phases.clear()  # as a worker that has not met the run: it reads the phase once
    assert tasks.evaluate_chunk(run_id, 0, "validate", 0) == "stored"
    tasks.reconcile()
    assert len(parsed) == 1


def test_the_phase_a_gather_keeps_is_the_phase_a_worker_reads_back(started_run):
    ctx, run_id = started_run
    for k in (0, 1):
        tasks.evaluate_chunk(run_id, 0, "evaluate", k)
    tasks.gather(run_id, 0, "evaluate")
    kept = {key: phase for key, phase in ctx.phases.items() if key[2:] == (0, "validate")}
    ctx.phases.clear()
    with ctx.sessions() as session:
        read = phases.parsed_phase(ctx, run_id, crud.run_phase(session, run_id))
    (key, phase), = kept.items()
    assert read.state == phase.state and read.task == phase.task and read.created == key[1]


def test_reading_a_state_pauses_garbage_collection_and_restores_it_as_it_was():
    assert gc.isenabled()
    with phases.without_gc():
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with phases.without_gc():
            pass
        assert not gc.isenabled()  # left as the caller had it
    finally:
        gc.enable()


def test_a_job_taken_by_a_worker_killed_before_it_started_is_enqueued_again(started_run):
    """RQ takes a job by moving it to an intermediate list, then marks it started: a worker
    killed in between leaves it "queued" in no queue (RQ's clean-up fails it after 11 min)."""
    ctx, run_id = started_run
    queue, connection = ctx.queue(), ctx.connection
    taken = connection.lmove(queue.key, queue.intermediate_queue_key).decode()
    assert taken == tasks.job_id(run_id, 0, "evaluate", "chunk0")
    assert Job.fetch(taken, connection=connection).get_status() == JobStatus.QUEUED
    # First seen taken: its worker may be starting it this very moment.
    assert tasks.reconcile() == [f"run {run_id}: evaluate 0: all 2 pending job(s) alive"]
    time.sleep(tasks.TAKEN_GRACE_S)
    assert tasks.reconcile() == [f"run {run_id}: enqueued evaluate 0: 1 chunk(s)"]
    assert connection.lpos(queue.key, taken) is not None
    assert connection.lpos(queue.intermediate_queue_key, taken) is None
    # The renewed job is judged afresh when a worker takes it in turn.
    connection.lrem(queue.key, 0, taken)
    connection.rpush(queue.intermediate_queue_key, taken)
    assert "alive" in tasks.reconcile()[0]


def test_starting_a_run_stores_the_probe_of_its_generation_0(started_run):
    from worker.evolution.init_diagnostics import initial_policies

    ctx, run_id = started_run
    with ctx.sessions() as session:
        stored = crud.get_run(session, run_id).initial_policies
    config = RunConfig.model_validate(CONFIG)
    expected = initial_policies(Evaluator(config), build_algorithm(config).init().population,
                                config.seed)
    assert stored == expected.model_dump(mode="json")
    assert stored["policies"] == CONFIG["population_size"]


@pytest.fixture
def evolved_run(tmp_path):
    """A run evolved to its end (its elites stored, so that it can be replayed), beside a
    worker context on a real Redis: (worker context, run id)."""
    with _system(tmp_path) as (client, ctx):
        run_id = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
        evolve_into(ctx.sessions, run_id)
        yield ctx, run_id


def _new_replay(ctx, run_id: int, player: str | None = None, *, started: bool) -> int:
    with ctx.sessions() as session:
        replay_id = crud.create_replay(session, ReplayCreate(run_id=run_id, episodes=1),
                                       ctx.settings, lambda *_: None).id
        if started:
            crud.start_replay(session, replay_id, player)
    return replay_id


def test_the_reconciler_plays_again_only_replays_whose_player_died_or_whose_job_failed(
        evolved_run):
    """Each running replay as the reconciler meets it: its player's heartbeat gone past the
    grace, or gone just now (a flushed Redis loses every heartbeat until the next beat); its
    job failed on its live player, or failed on another incarnation; a live player with its
    job started or gone; a plain rq worker's (no player); a dead API process's (no heartbeat
    to judge: an API starting on its host does, backend.api_player). Only the first and the
    third go back on the queue."""
    ctx, run_id = evolved_run
    players = {"dead": "w-dead", "just-gone": "w-gone", "failed": "w-live",
               "failed-elsewhere": "w-live", "started": "w-live", "no-job": "w-live",
               "no-player": None, "dead-api": dead_api_player()}
    ids = {name: _new_replay(ctx, run_id, player, started=True)
           for name, player in players.items()}
    ctx.connection.set(alive_key("w-live"), 1)
    grace_ms = int(reconciling.PLAYER_GRACE_S * 1000)  # first seen missing long ago:
    for dead in ("w-dead", players["dead-api"]):
        ctx.connection.set(gone_key(dead), 1, px=reconciling.GONE_MARK_MS - grace_ms - 1000)
    for name, status, worker in (
            ("dead", JobStatus.STARTED, "w-dead"), ("just-gone", JobStatus.STARTED, "w-gone"),
            ("failed", JobStatus.FAILED, "w-live"),
            ("failed-elsewhere", JobStatus.FAILED, "w-live-before"),
            ("started", JobStatus.STARTED, "w-live")):
        job = ctx.queue(None).enqueue_call("builtins.print", job_id=replay_job_id(ids[name]))
        ctx.connection.lrem(ctx.queue(None).key, 0, job.id)
        job.worker_name = worker
        job.save()
        job.set_status(status)
    actions = reconciling.reconcile()
    with ctx.sessions() as session:
        statuses = {name: crud.get_replay(session, i).status for name, i in ids.items()}
    queued = {name for name, i in ids.items()
              if _status(ctx.connection, replay_job_id(i)) == JobStatus.QUEUED}
    assert statuses == {**{name: "running" for name in ids}, "dead": "queued",
                        "failed": "queued"}
    assert queued == {"dead", "failed"}
    assert f"replay {ids['dead']}: its worker w-dead died while it played it; enqueued again" \
        in actions
    assert f"replay {ids['failed']}: its job failed on w-live: no traceback; enqueued again" \
        in actions


def test_a_replay_played_by_a_worker_without_a_heartbeat_names_no_player(evolved_run):
    """Such a worker (a plain ``rq worker``) would otherwise be judged dead as it plays."""
    ctx, run_id = evolved_run
    replay_id = _new_replay(ctx, run_id, started=False)
    outcome = tasks.replay(replay_id)
    with ctx.sessions() as session:
        played = crud.get_replay(session, replay_id)
    assert ctx.beats is False and outcome == "completed"
    assert played.player is None and played.status == "completed"


def _status(connection: Redis, job_id: str) -> JobStatus | None:
    try:
        return Job.fetch(job_id, connection=connection).get_status()
    except NoSuchJobError:
        return None
