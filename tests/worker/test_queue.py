"""Runs through the real queue: API + Redis + worker processes, against the in-process loop."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime

import httpx
import pytest
from fastapi.testclient import TestClient
from redis import Redis
from rq import Queue
from rq.exceptions import NoSuchJobError
from rq.job import Job, JobStatus
from rq.registry import StartedJobRegistry

from backend import crud
from backend.main import create_app
from backend.settings import DEFAULT_MAX_REPLAY_EPISODES, Settings
from harness.processes import (
    free_port,
    redis_server,
    start_worker,
    stop,
    wait_alive,
    wait_for,
    wait_healthy,
)
from worker.evolution import loop
from worker.evolution.config import RunConfig

# CartPole capped at 100 steps: a generation is at most 48 episodes of 100 steps, the same for
# each test's workers and its in-process reference (uncapped, a learnt policy's 500-step
# episodes made each later generation five times that, and pinned nothing more).
CONFIG = {"env": {"id": "CartPole-v1", "max_episode_frames": 100}, "population_size": 24,
          "truncation": 5,
          "elite_candidates": 4, "validation_episodes": 6, "max_generations": 5,
          "chunk_size": 6, "seed": 7}


@pytest.fixture
def system(tmp_path):
    """Redis, the API (test client) and a database file, with workers added by the test."""
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    workers = []
    with redis_server(tmp_path) as redis_url:
        app = create_app(Settings(database_url=database_url, redis_url=redis_url))
        with TestClient(app) as client:
            def add_worker(name: str):
                """A worker, returned once it beats: the tests' own waits then time the
                system (a rescue, a heartbeat), not a loaded machine's imports."""
                workers.append(start_worker(redis_url, database_url, name,
                                            log=tmp_path / f"{name}.log"))
                wait_alive(redis_url, workers[-1], name)
                return workers[-1]

            yield client, add_worker, redis_url
        for process in workers:
            stop(process)


def _finished(client, run_id: int):
    run = client.get(f"/api/v1/runs/{run_id}").json()
    return run if run["status"] in ("completed", "failed", "cancelled") else None


def _reference(config: dict):
    return [r for r in loop.run(RunConfig.model_validate(config)) if r.kind == "generation"]


def _stored(client, run_id: int):
    items = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,fitness,"
                       "elite_validation_mean,frames_total").json()["items"]
    elites = [client.get(f"/api/v1/runs/{run_id}/elites/{g['index']}").json()["genome"]
              for g in items]
    return items, elites


def test_run_through_two_workers_equals_the_in_process_evolution(system):
    """Its final test too, fanned out in three jobs of at most two episodes."""
    client, add_worker, _ = system
    add_worker("w1")
    add_worker("w2")
    _run_equals_the_in_process_one(client, {**CONFIG, "test_episodes": 5,
                                            "test_chunk_episodes": 2})


def _run_equals_the_in_process_one(client, config: dict) -> tuple[int, list]:
    """Submit, wait, and compare every stored generation and the test with ``loop.run``."""
    run_id = client.post("/api/v1/runs", json={"config": config}).json()["id"]
    run = wait_for(lambda: _finished(client, run_id))
    assert run["status"] == "completed", run["error"]
    items, elites = _stored(client, run_id)
    *reference, test = loop.run(RunConfig.model_validate(run["config"]))
    assert [g["fitness"] for g in items] == [r.fitness for r in reference]
    assert elites == [r.elite for r in reference]
    assert [g["frames_total"] for g in items] == [r.frames_total for r in reference]
    assert test.kind == "test" and run["test_score"] == test.test_mean
    assert run["test_returns"] == test.test_returns and run["frames_test"] == test.frames_test
    return run_id, reference


SLOW = {**CONFIG, "eval_slots": 1, "validation_episodes": 20, "max_generations": 4}
# OpenAI-ES: its means live in the database (checkpoints), its perturbations name them.
ES_CONFIG = {**CONFIG, "algorithm": "es", "population_size": 12, "chunk_size": 4,
             "validation_episodes": 4, "max_generations": 4,
             "es": {"sigma": 0.1, "learning_rate": 0.05}}
ES_SLOW = {**ES_CONFIG, "eval_slots": 1, "validation_episodes": 20}


def _generations(client, run_id: int) -> int:
    return client.get(f"/api/v1/runs/{run_id}").json()["generations_done"]


def _assert_identical_to_reference(client, run_id: int) -> None:
    run = wait_for(lambda: _finished(client, run_id), timeout=300)
    assert run["status"] == "completed", run["error"]
    items, elites = _stored(client, run_id)
    reference = _reference(client.get(f"/api/v1/runs/{run_id}").json()["config"])
    assert [g["fitness"] for g in items] == [r.fitness for r in reference]
    assert [g["elite_validation_mean"] for g in items] == [
        r.elite_validation_mean for r in reference]
    assert elites == [r.elite for r in reference]


# The kill lands in generation 0; one generation after the recovery shows the run going on
# (the GA's SLOW has 4, whose last two pinned nothing more).
@pytest.mark.parametrize("config", [{**SLOW, "max_generations": 2}, ES_SLOW], ids=["ga", "es"])
def test_a_worker_killed_mid_chunk_costs_time_not_results(system, config):
    client, add_worker, redis_url = system
    victim = add_worker("victim")
    run_id = client.post("/api/v1/runs", json={"config": config}).json()["id"]
    connection = Redis.from_url(redis_url)
    started = StartedJobRegistry("hne", connection=connection)
    killed = wait_for(lambda: _stopped_mid_chunk(client, victim, started, run_id), every=0.02,
                      what="the victim frozen while it plays a chunk not yet stored")
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    add_worker("rescuer")
    # The killed chunk is found (worker heartbeat gone) and runs again well within a minute;
    # how long it then takes to play is the machine's speed, not the rescue's.
    wait_for(lambda: all(_run_again(connection, j) for j in killed), timeout=60,
             what=f"the killed chunks {killed} started again by the rescuer")
    _assert_identical_to_reference(client, run_id)


def _stopped_mid_chunk(client, victim, started: StartedJobRegistry, run_id: int) -> list[str]:
    """The chunk jobs the victim has started and not stored, with the victim frozen (SIGSTOP)
    so that none moves on before the kill; empty, and the victim thawed, if there are none.

    A kill between a chunk's store and RQ's mark that it finished (milliseconds of Redis
    writes) costs nothing, so the job is never run again and stays started on the dead worker:
    the rescue this test waits for could not come (CI saw it once, at stop 46)."""
    if not any("chunk" in j for j in started.get_job_ids()):
        return []
    victim.send_signal(signal.SIGSTOP)
    with client.app.state.sessions() as session:
        unstored = [j for j in started.get_job_ids() if "chunk" in j
                    and int(j.rsplit("chunk", 1)[1]) not in crud.stored_chunk_numbers(
                        session, run_id, *_generation_and_phase(j))]
    if not unstored:
        victim.send_signal(signal.SIGCONT)
    return unstored


def _generation_and_phase(job_id: str) -> tuple[int, str]:
    """``hne-<run>-<generation>-<phase>-chunk<k>`` (worker.reconciling.job_id)."""
    _, _, generation, phase, _ = job_id.split("-")
    return int(generation), phase


def _run_again(connection: Redis, job_id: str) -> bool:
    """The job has finished, or is started on a worker other than the killed one."""
    try:
        job = Job.fetch(job_id, connection=connection)
    except NoSuchJobError:  # between the reconciler's removal and its new enqueue
        return False
    status = job.get_status(refresh=True)
    return status == JobStatus.FINISHED or (status == JobStatus.STARTED and bool(
        job.worker_name) and not job.worker_name.startswith("victim"))


def test_an_emptied_redis_costs_time_not_results(system):
    client, add_worker, redis_url = system
    add_worker("w1")
    add_worker("w2")
    run_id = client.post("/api/v1/runs", json={"config": {**CONFIG, "max_generations": 6}}
                         ).json()["id"]
    wait_for(lambda: _generations(client, run_id) >= 2, every=0.02)
    Redis.from_url(redis_url).flushall()
    _assert_identical_to_reference(client, run_id)


def test_cancel_stops_the_run_and_drops_its_queued_jobs(system):
    client, add_worker, redis_url = system
    add_worker("w1")
    run_id = client.post("/api/v1/runs", json={"config": {**SLOW, "max_generations": 50}}
                         ).json()["id"]
    wait_for(lambda: _generations(client, run_id) >= 1, every=0.05)
    cancelled = client.post(f"/api/v1/runs/{run_id}/cancel").json()
    assert cancelled["status"] == "cancelled"
    done_then = _generations(client, run_id)
    queue = Queue("hne", connection=Redis.from_url(redis_url))
    assert not [j for j in queue.get_job_ids() if j.startswith(f"hne-{run_id}-")]
    # Nor is its gather left deferred on chunks that will never run (issue 31).
    assert not [j for j in queue.deferred_job_registry.get_job_ids()
                if j.startswith(f"hne-{run_id}-")]
    time.sleep(3)
    assert _generations(client, run_id) <= done_then + 1  # at most the generation in flight
    assert client.get(f"/api/v1/runs/{run_id}").json()["status"] == "cancelled"


def test_cancel_stops_a_chunk_in_the_middle_and_frees_its_worker(system):
    client, add_worker, redis_url = system
    add_worker("w1")
    # One chunk of 32 individuals x 100 episodes, one at a time: many seconds of work.
    long_chunk = {**CONFIG, "population_size": 32, "chunk_size": 32, "eval_slots": 1,
                  "episodes_per_individual": 100}
    run_id = client.post("/api/v1/runs", json={"config": long_chunk}).json()["id"]
    connection = Redis.from_url(redis_url)
    started = StartedJobRegistry("hne", connection=connection)
    chunk_id = f"hne-{run_id}-0-evaluate-chunk0"
    wait_for(lambda: chunk_id in started.get_job_ids(), every=0.02)
    time.sleep(0.5)
    client.post(f"/api/v1/runs/{run_id}/cancel")
    cancelled_at = time.monotonic()
    job = Job.fetch(chunk_id, connection=connection)
    wait_for(lambda: job.get_status(refresh=True) == JobStatus.FINISHED, every=0.05, timeout=10)
    assert time.monotonic() - cancelled_at < 3
    assert job.return_value().startswith("interrupted")
    assert client.get(f"/api/v1/runs/{run_id}").json()["generations_done"] == 0


def test_pause_waits_for_the_generation_and_resume_ends_identical(system):
    client, add_worker, _ = system
    add_worker("w1")
    run_id = client.post("/api/v1/runs", json={"config": {**CONFIG, "max_generations": 8}}
                         ).json()["id"]
    wait_for(lambda: _generations(client, run_id) >= 1, every=0.02)
    requested = client.post(f"/api/v1/runs/{run_id}/pause").json()
    assert requested["status"] in ("running", "paused")
    paused = wait_for(lambda: (r := client.get(f"/api/v1/runs/{run_id}").json())["status"]
                      == "paused" and r)
    held = paused["generations_done"]
    assert held < 8
    time.sleep(2)
    assert _generations(client, run_id) == held
    assert client.post(f"/api/v1/runs/{run_id}/resume").json()["status"] == "queued"
    _assert_identical_to_reference(client, run_id)


def test_queue_status_lists_workers_queue_lengths_and_failed_jobs(system):
    client, add_worker, _ = system
    add_worker("w-status")
    # Listed as its incarnation: the slot name, its pid and a random tag.
    wait_for(lambda: [w for w in client.get("/api/v1/queue").json()["workers"]
                      if w["name"].startswith("w-status-") and w["alive"]])
    body = client.get("/api/v1/queue").json()
    assert body["available"] and list(body["queues"]["hne"]) == list(body["queue_fields"]) == [
        "queued", "started", "abandoned", "deferred", "failed"]
    worker = next(w for w in body["workers"] if w["name"].startswith("w-status-"))
    assert worker["state"] in ("idle", "busy") and worker["last_heartbeat"]
    assert worker["name"] == f"w-status-{worker['pid']}-{worker['name'].rsplit('-', 1)[1]}"
    assert worker["queues"] == ["hne"] and set(body["queues"]) == {"hne", "hne-bf16"}
    # Busy for seconds on one chunk, it still shows a heartbeat of seconds ago (RQ's own is
    # not renewed during a job) and the run its job belongs to.
    run_id = client.post("/api/v1/runs", json={"config": {  # 200-step episodes, one at a time
        **CONFIG, "env": {"id": "Pendulum-v1"}, "eval_slots": 1,
        "episodes_per_individual": 100}}).json()["id"]

    def busy():
        found = [w for w in client.get("/api/v1/queue").json()["workers"]
                 if w["name"] == worker["name"] and w["current_job"]]
        return found and found[0]

    first = wait_for(busy, timeout=60)
    time.sleep(5)
    later = busy()
    client.post(f"/api/v1/runs/{run_id}/cancel")
    assert later and later["run_id"] == run_id and later["current_job"].startswith(
        f"hne-{run_id}-")
    seen = datetime.fromisoformat(later["last_heartbeat"])
    assert (datetime.now(UTC) - seen).total_seconds() < 4
    assert later["last_heartbeat"] != first["last_heartbeat"]


def test_a_run_that_fails_is_marked_failed_with_its_traceback(system):
    client, add_worker, _ = system
    add_worker("w-fail")
    run_id = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
    # Corrupt the stored config behind the API's back, as a bug or a bad migration would.
    with client.app.state.sessions() as session:
        from backend.models import Run

        run = session.get(Run, run_id)
        run.config = {**run.config, "env": {**run.config["env"], "max_episode_frames": 0}}
        session.commit()
    failed = wait_for(lambda: (r := client.get(f"/api/v1/runs/{run_id}").json())["status"]
                      == "failed" and r, timeout=60)
    assert "Traceback" in failed["error"] and "max_episode_frames" in failed["error"]


def _waiting_jobs(redis_url: str, run_id: int) -> list[str]:
    """The run's jobs on the queue or deferred on others."""
    queue = Queue("hne", connection=Redis.from_url(redis_url))
    return [j for j in [*queue.get_job_ids(), *queue.deferred_job_registry.get_job_ids()]
            if j.startswith(f"hne-{run_id}-")]


def test_a_run_failing_mid_generation_or_deleted_leaves_no_job_waiting(system):
    """A failed chunk left the run's other chunks queued and its gather deferred for ever;
    so did a deleted run's (issue 31: the Workers page said "deferred 1")."""
    client, add_worker, redis_url = system
    first = add_worker("w1")
    failing, deleted = (client.post("/api/v1/runs", json={"config": {
        **SLOW, "max_generations": 50}}).json()["id"] for _ in range(2))
    wait_for(lambda: _generations(client, failing) >= 1, every=0.05)
    with client.app.state.sessions() as session:  # its next chunk cannot decode its config
        from backend.models import Run

        run = session.get(Run, failing)
        run.config = {**run.config, "env": {**run.config["env"], "max_episode_frames": 0}}
        session.commit()
    # w1 keeps the phases it parsed (a run's config cannot change), so the broken config is
    # read by a worker that has not parsed this run: w1 leaves (its chunk in progress is
    # abandoned, as on any SIGTERM, and runs again on w2).
    stop(first, timeout=60)
    add_worker("w2")
    wait_for(lambda: client.get(f"/api/v1/runs/{failing}").json()["status"] == "failed",
             timeout=60)
    assert _waiting_jobs(redis_url, failing) == []
    assert client.delete(f"/api/v1/runs/{deleted}").status_code == 204
    assert _waiting_jobs(redis_url, deleted) == []


def test_killing_and_restarting_the_api_mid_run_costs_nothing(tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    with redis_server(tmp_path) as redis_url:
        port = free_port()
        env = {**os.environ, "DATABASE_URL": database_url, "REDIS_URL": redis_url}
        base = f"http://127.0.0.1:{port}/api/v1"

        def serve() -> subprocess.Popen:
            process = subprocess.Popen([sys.executable, "-m", "worker.cli", "serve", "--port",
                                        str(port)], env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)

            wait_healthy(base, timeout=60)
            return process

        api = serve()
        worker = start_worker(redis_url, database_url, "w-api", log=tmp_path / "w-api.log")
        try:
            config = {**CONFIG, "max_generations": 6}
            run_id = httpx.post(f"{base}/runs", json={"config": config}).json()["id"]
            wait_for(lambda: httpx.get(f"{base}/runs/{run_id}").json()["generations_done"] >= 2,
                     every=0.02)
            api.send_signal(signal.SIGKILL)
            api.wait()
            api = serve()
            client = httpx.Client(base_url=base.removesuffix("/api/v1"))
            _assert_identical_to_reference(client, run_id)
        finally:
            stop(worker)
            api.terminate()
            api.wait(timeout=30)


def test_two_runs_share_one_worker_generation_by_generation(system):
    client, add_worker, _ = system
    first = client.post("/api/v1/runs", json={"config": {**CONFIG, "max_generations": 4}}
                        ).json()["id"]
    second = client.post("/api/v1/runs", json={"config": {**CONFIG, "max_generations": 4,
                                                          "seed": 8}}).json()["id"]
    add_worker("w-shared")
    wait_for(lambda: _finished(client, first) and _finished(client, second))
    stamps = {}
    for run_id in (first, second):
        items = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,created_at"
                           ).json()["items"]
        stamps[run_id] = [g["created_at"] for g in items]
    # Interleaved: the second run had stored generations before the first one finished.
    assert min(stamps[second]) < max(stamps[first])
    assert min(stamps[first]) < max(stamps[second])


def test_run_through_workers_on_postgres_equals_the_in_process_evolution(tmp_path):
    from harness.databases import postgres_database

    with postgres_database() as database_url, redis_server(tmp_path) as redis_url:
        app = create_app(Settings(database_url=database_url, redis_url=redis_url))
        workers = [start_worker(redis_url, database_url, f"pg-{i}", log=tmp_path / f"pg-{i}.log")
                   for i in range(2)]
        try:
            with TestClient(app) as client:
                run_id = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]
                _assert_identical_to_reference(client, run_id)
        finally:
            for process in workers:
                stop(process)
            app.state.engine.dispose()


def test_a_replay_is_played_by_a_worker_and_matches_its_recorded_returns(system):
    client, add_worker, redis_url = system
    add_worker("w1")
    run_id = client.post("/api/v1/runs", json={"config": {**CONFIG, "max_generations": 2}}
                         ).json()["id"]
    wait_for(lambda: _finished(client, run_id))
    replay_id = client.post("/api/v1/replays", json={"run_id": run_id, "episodes": 3}
                            ).json()["id"]
    done = wait_for(lambda: (r := client.get(f"/api/v1/replays/{replay_id}").json())
                    ["status"] in ("completed", "failed") and r, every=0.05)
    assert done["status"] == "completed", done["error"]
    assert done["matches_recorded"] is True
    assert client.get(done["video_url"]).content[:6] == b"GIF89a"
    job = Job.fetch(f"hne-replay-{replay_id}", connection=Redis.from_url(redis_url))
    # The row is stored before RQ marks its job finished: the mark is waited for.
    wait_for(lambda: job.get_status(refresh=True) == JobStatus.FINISHED,
             what="RQ's finish mark on the replay's job")
    assert job.return_value() == "completed"


def test_a_replay_whose_worker_is_killed_is_played_again_by_another_and_matches_one_unharmed(
        system):
    """A killed worker's replay was left "running" for ever: nothing but its job knew it."""
    client, add_worker, _ = system
    victim = add_worker("victim")
    uncapped = {**CONFIG, "env": {"id": "CartPole-v1"}, "max_generations": 2}
    run_id = client.post("/api/v1/runs", json={"config": uncapped}).json()["id"]
    wait_for(lambda: _finished(client, run_id))
    # The most seeds a server allows: a hundred of the elite's 500-step episodes, then a GIF.
    request = {"run_id": run_id, "seeds": list(range(DEFAULT_MAX_REPLAY_EPISODES))}
    replay_id = client.post("/api/v1/replays", json=request).json()["id"]

    def status() -> str:
        return client.get(f"/api/v1/replays/{replay_id}").json()["status"]

    wait_for(lambda: status() == "running", every=0.02, what="the victim playing the replay")
    victim.send_signal(signal.SIGSTOP)  # frozen where it plays, then killed there
    assert status() == "running", "the replay ended before the victim could be killed"
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    add_worker("rescuer")
    played = wait_for(lambda: (r := client.get(f"/api/v1/replays/{replay_id}").json())
                      ["status"] in ("completed", "failed") and r,
                      what=f"replay {replay_id}, killed with its worker, played again")
    assert played["status"] == "completed", played["error"]
    again_id = client.post("/api/v1/replays", json=request).json()["id"]
    again = wait_for(lambda: (r := client.get(f"/api/v1/replays/{again_id}").json())
                     ["status"] in ("completed", "failed") and r)
    assert len(played["returns"]) == DEFAULT_MAX_REPLAY_EPISODES
    assert (played["returns"], played["frames"]) == (again["returns"], again["frames"])


def test_an_es_run_through_two_workers_equals_the_in_process_run_and_replays_in_a_fresh_process(
        system, tmp_path):
    """The means live in the database (by digest); the downloaded elite carries its mean and
    replays its recorded returns in a new process; the weights download decodes it too."""
    client, add_worker, _ = system
    add_worker("w1")
    add_worker("w2")
    run_id, reference = _run_equals_the_in_process_one(
        client, {**ES_CONFIG, "test_episodes": 4, "test_chunk_episodes": 2})
    stats = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,algorithm_stats"
                       ).json()["items"]
    assert [g["algorithm_stats"] for g in stats] == [r.algorithm_stats or None
                                                     for r in reference]
    document = client.get(f"/api/v1/runs/{run_id}/elites/2").json()
    assert list(document["checkpoints"]) == [document["genome"]["base"]]
    path = tmp_path / "elite.json"
    path.write_text(json.dumps(document))
    replayed = subprocess.run([sys.executable, "-m", "worker.cli", "replay", str(path)],
                              capture_output=True, text=True, timeout=120)
    assert replayed.returncode == 0, replayed.stderr
    assert "matches the recorded validation returns" in replayed.stdout
    weights = client.get(f"/api/v1/runs/{run_id}/elites/2/weights.safetensors")
    assert weights.status_code == 200 and len(weights.content) > 1000


# Observation normalisation: every chunk's sampled sums are stored and added up by the gather.
NORM_CONFIG = {"env": {"id": "Hopper-v5", "max_episode_frames": 100}, "population_size": 12,
               "truncation": 3, "elite_candidates": 3, "validation_episodes": 3,
               "max_generations": 3, "chunk_size": 4, "seed": 5,
               "policy": {"hidden_sizes": [16], "observation_norm": "running",
                          "observation_sample_prob": 0.2}}


def test_a_normalised_run_through_two_workers_equals_the_in_process_run_and_replays(
        system, tmp_path):
    """Chunks sampled on two workers sum to the in-process statistics, so every generation
    reads the same normaliser; the downloaded elite carries it and replays elsewhere."""
    client, add_worker, _ = system
    add_worker("w1")
    add_worker("w2")
    run_id, reference = _run_equals_the_in_process_one(
        client, {**NORM_CONFIG, "test_episodes": 3, "test_chunk_episodes": 2})
    assert reference[0].observation_norm.count == 0 < reference[-1].observation_norm.count
    for generation, report in enumerate(reference):
        document = client.get(f"/api/v1/runs/{run_id}/elites/{generation}").json()
        assert document["observation_norm"] == report.observation_norm.model_dump(mode="json")
    path = tmp_path / "elite.json"
    path.write_text(json.dumps(document))
    replayed = subprocess.run([sys.executable, "-m", "worker.cli", "replay", str(path)],
                              capture_output=True, text=True, timeout=120)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    assert "matches the recorded validation returns" in replayed.stdout
