"""`hne up` runs the whole system with no setup, and leaves no process behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from harness.processes import alive, children, free_port, wait_for, wait_healthy

HNE = [sys.executable, "-m", "worker.cli"]


def _child_pids(pid: int) -> list[int]:
    return list(children(pid))


def _start(tmp_path: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("REDIS_URL", "DATABASE_URL")}
    process = subprocess.Popen([*HNE, "up", "--port", str(port), "--workers", "2"], cwd=tmp_path,
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}/api/v1"
    wait_healthy(base)
    return process, base


def test_up_runs_a_submitted_evolution_and_stops_everything_on_sigterm(tmp_path):
    process, base = _start(tmp_path)
    children = _child_pids(process.pid)
    assert len(children) == 4  # redis-server, the API and two workers
    run = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick",
                                           "config": {"max_generations": 3}}).json()
    done = wait_for(lambda: (r := httpx.get(f"{base}/runs/{run['id']}").json())["status"]
                    in ("completed", "failed") and r, timeout=120)
    assert done["status"] == "completed" and done["generations_done"] == 3
    assert (tmp_path / "data" / "hne.db").exists()
    # Stopped in the middle of a long run's chunk: quickly, and Redis last (no worker finds
    # its Redis gone and complains about it).
    long = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick", "config": {
        "max_generations": 50, "eval_slots": 1, "episodes_per_individual": 50}}).json()
    wait_for(lambda: httpx.get(f"{base}/runs/{long['id']}").json()["status"] == "running")
    stopping = time.monotonic()
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 0
    assert time.monotonic() - stopping <= 10.5
    assert [pid for pid in children if alive(pid)] == []
    logs = "".join(p.read_text() for p in (tmp_path / "data" / "logs").glob("worker-*.log"))
    assert "heartbeat failed" not in logs and "Traceback" not in logs, logs[-2000:]


def test_children_die_with_a_killed_supervisor(tmp_path):
    process, _ = _start(tmp_path)
    children = _child_pids(process.pid)
    assert len(children) == 4
    process.kill()
    process.wait()
    wait_for(lambda: not [pid for pid in children if alive(pid)], timeout=30)
    time.sleep(0.1)


def test_up_uses_the_redis_and_database_it_is_given(tmp_path):
    from harness.databases import postgres_database
    from harness.processes import redis_server

    with postgres_database() as database_url, redis_server(tmp_path) as redis_url:
        port = free_port()
        env = {**os.environ, "REDIS_URL": redis_url, "DATABASE_URL": database_url}
        process = subprocess.Popen([*HNE, "up", "--port", str(port), "--workers", "1"],
                                   cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.STDOUT)
        base = f"http://127.0.0.1:{port}/api/v1"
        try:
            wait_healthy(base)
            assert len(_child_pids(process.pid)) == 2  # the API and the worker: no own Redis
            run = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick",
                                                   "config": {"max_generations": 2}}).json()
            done = wait_for(lambda: (r := httpx.get(f"{base}/runs/{run['id']}").json())
                            ["status"] in ("completed", "failed") and r, timeout=120)
            assert done["status"] == "completed"
            assert not (tmp_path / "data" / "hne.db").exists()
        finally:
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=60)


def test_up_starts_bf16_workers_where_the_cpu_has_amx_and_refuses_them_elsewhere(tmp_path):
    from worker.numerics import cpu_has_amx

    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("REDIS_URL", "DATABASE_URL")}
    command = [*HNE, "up", "--port", str(port), "--workers", "1", "--bf16-workers", "1"]
    if not cpu_has_amx():
        refused = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True,
                                 text=True, timeout=60)
        assert refused.returncode == 2 and "this CPU has no AMX" in refused.stderr
        return
    process = subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        wait_healthy(base)
        assert len(_child_pids(process.pid)) == 4  # redis-server, the API, two workers
        wait_for(lambda: sorted(w["queues"] for w in httpx.get(f"{base}/queue").json()[
            "workers"] if w["alive"]) == [["hne"], ["hne-bf16"]], timeout=120)
        run = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick", "config": {
            "max_generations": 2, "numerics": "bf16"}}).json()
        done = wait_for(lambda: (r := httpx.get(f"{base}/runs/{run['id']}").json())["status"]
                        in ("completed", "failed") and r, timeout=120)
        assert done["status"] == "completed", done["error"]
    finally:
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=60) == 0
