"""The opt-in bf16 profile end to end: refused where nothing can play it, routed to its own
queue, played by `hne worker --numerics bf16` and `hne evolve` where the CPU has AMX.

A CPU without AMX cannot run the profile at all, so there the tests that would play it check
instead that each entry point refuses it with a message naming AMX (``_AMX`` picks the branch).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from redis import Redis
from rq import Queue

from backend import crud
from backend.main import create_app
from backend.migrate import upgrade
from backend.queue import BF16_QUEUE, QUEUE_NAME
from backend.schemas import RunCreate
from backend.settings import Settings
from harness.processes import redis_server, start_worker, stop, wait_for
from worker import tasks
from worker.evolution.algorithms import build_algorithm
from worker.evolution.config import RunConfig
from worker.numerics import cpu_has_amx

_AMX = cpu_has_amx()
CONFIG = {"env": {"id": "CartPole-v1"}, "population_size": 8, "truncation": 2,
          "elite_candidates": 2, "validation_episodes": 2, "max_generations": 2,
          "chunk_size": 4, "test_episodes": 2, "seed": 5}
BF16 = {**CONFIG, "numerics": "bf16"}


def _hne(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "worker.cli", *args], capture_output=True,
                          text=True, timeout=600)


def _error(response) -> dict:
    assert response.status_code == 422, response.text
    return response.json()["detail"][0]


def test_a_bf16_run_or_replay_is_refused_at_its_field_while_no_bf16_worker_is_connected(
        tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    elite = json.loads(Path("tests/fixtures/elites/hne-lunarlander-relu.json").read_text())
    elite["config"]["numerics"] = "bf16"
    with redis_server(tmp_path) as redis_url:
        for settings, where in ((Settings(database_url=database_url, redis_url=redis_url),
                                 "no worker of that profile is connected"),
                                (Settings(database_url=database_url), "has no queue")):
            with TestClient(create_app(settings)) as client:
                stored = client.get("/api/v1/runs").json()["total"]
                for path in ("/api/v1/runs", "/api/v1/runs-check"):
                    error = _error(client.post(path, json={"config": BF16}))
                    assert error["field"] == "config.numerics"
                    assert "hne worker --numerics bf16" in error["message"]
                    assert where in error["message"]
                error = _error(client.post("/api/v1/replays", json={"elite": elite}))
                assert error["field"] == "elite" and "bf16" in error["message"]
                assert client.get("/api/v1/runs").json()["total"] == stored  # none was stored
                assert client.post("/api/v1/runs", json={"config": CONFIG}).status_code == 201


def test_a_bf16_runs_jobs_wait_on_their_own_queue_which_portable_workers_do_not_read(
        tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    upgrade(database_url)
    with redis_server(tmp_path) as redis_url:
        connection = Redis.from_url(redis_url)
        ctx = tasks.configure(Settings(database_url=database_url, redis_url=redis_url),
                              connection)
        with ctx.sessions() as session:
            fresh, started = (run.id for run in crud.create_runs(
                session, RunCreate(config=BF16, repeats=2), ctx.settings))
            config = RunConfig.model_validate(BF16)
            crud.init_state(session, started,
                            build_algorithm(config).init().model_dump(mode="json"))
        actions = tasks.reconcile()
        assert f"run {fresh}: start enqueued" in actions
        bf16, portable = Queue(BF16_QUEUE, connection=connection), Queue(QUEUE_NAME,
                                                                          connection=connection)
        assert portable.job_ids == []
        assert set(bf16.job_ids) == {f"hne-{fresh}-start", tasks.job_id(started, 0, "evaluate",
                                                                          "chunk0"),
                                     tasks.job_id(started, 0, "evaluate", "chunk1")}
        # Its gather, enqueued once every chunk is stored, goes the same way.
        assert tasks.ensure_gather(ctx, started, 0, "evaluate", config.numerics)
        assert bf16.job_ids[-1] == tasks.job_id(started, 0, "evaluate", "gather")
        assert portable.job_ids == []


def test_a_portable_process_refuses_to_play_a_bf16_run_and_marks_it_failed(tmp_path):
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    upgrade(database_url)
    with redis_server(tmp_path) as redis_url:
        ctx = tasks.configure(Settings(database_url=database_url, redis_url=redis_url),
                              Redis.from_url(redis_url))
        with ctx.sessions() as session:
            (run,) = crud.create_runs(session, RunCreate(config=BF16), ctx.settings)
        with pytest.raises(Exception, match="numerics: 'bf16' needs oneDNN's AMX kernels"):
            tasks.start_run(run.id)
        with ctx.sessions() as session:
            failed = crud.get_run(session, run.id)
            assert failed.status == "failed" and "AMX" in failed.error


@pytest.mark.processes
def test_bf16_runs_play_on_bf16_workers_only_and_equal_hne_evolve_under_bf16(tmp_path):
    """With a bf16 worker beside a portable one, each run is played by the worker of its
    profile, the bf16 run equals `hne evolve` of the same config bit for bit, and its elite
    replays to its recorded returns on the bf16 worker and under `hne replay`. Without AMX,
    `hne worker --numerics bf16` and `hne evolve` refuse, naming AMX."""
    config_file = tmp_path / "bf16.json"
    config_file.write_text(json.dumps(BF16))
    evolved = _hne("evolve", "--config", str(config_file), "--quiet", "--out",
                   str(tmp_path / "evolved"))
    database_url = f"sqlite:///{tmp_path / 'hne.db'}"
    if not _AMX:
        assert evolved.returncode == 2 and "this CPU has no AMX" in evolved.stderr
        with redis_server(tmp_path) as redis_url:
            worker = start_worker(redis_url, database_url, "bf16", "--numerics", "bf16",
                                  log=tmp_path / "bf16.log")
            assert worker.wait(timeout=120) == 2
            assert "this CPU has no AMX" in worker.output()
        return
    assert evolved.returncode == 0, evolved.stderr
    reference = json.loads((tmp_path / "evolved" / "elite.json").read_text())
    assert reference["numerics"]["onednn_max_cpu_isa"] == "AVX512_CORE_AMX"
    with redis_server(tmp_path) as redis_url:
        settings = Settings(database_url=database_url, redis_url=redis_url)
        workers = [start_worker(redis_url, database_url, "portable",
                                log=tmp_path / "portable.log"),
                   start_worker(redis_url, database_url, "fast", "--numerics", "bf16",
                                log=tmp_path / "fast.log")]
        try:
            with TestClient(create_app(settings)) as client:
                wait_for(lambda: client.post("/api/v1/runs-check", json={"config": BF16})
                         .status_code == 200, timeout=120)
                fast = client.post("/api/v1/runs", json={"config": BF16}).json()["id"]
                portable = client.post("/api/v1/runs", json={"config": CONFIG}).json()["id"]

                def finished():
                    runs = [client.get(f"/api/v1/runs/{i}").json() for i in (fast, portable)]
                    return all(r["status"] == "completed" for r in runs) and runs

                wait_for(finished, timeout=300)
                elite, other = (client.get(f"/api/v1/runs/{i}/elites/latest").json()
                                for i in (fast, portable))
                replay = client.post("/api/v1/replays", json={"run_id": fast}).json()
                played = wait_for(lambda: (r := client.get(f"/api/v1/replays/{replay['id']}")
                                           .json())["status"] in ("completed", "failed") and r,
                                  timeout=120)
                assert played["matches_recorded"], played
        finally:
            for worker in workers:
                stop(worker)
    # Each worker refuses the other profile's runs (the run would fail), and a generation
    # records the profile of the process that gathered it.
    assert elite["numerics"]["onednn_max_cpu_isa"] == "AVX512_CORE_AMX"
    assert other["numerics"]["onednn_max_cpu_isa"] == "AVX2"
    assert (elite["genome"], elite["validation"]) == (reference["genome"],
                                                       reference["validation"])
    replay_file = tmp_path / "elite.json"
    replay_file.write_text(json.dumps(elite))
    replayed = _hne("replay", str(replay_file))
    assert replayed.returncode == 0 and "matches the recorded" in replayed.stdout, (
        replayed.stdout + replayed.stderr)
