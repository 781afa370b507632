"""`hne up` runs the whole system with no setup, and leaves no process behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.worker.factories import free_port, wait_for, wait_healthy

HNE = [sys.executable, "-m", "worker.cli"]


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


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
    children = _children(process.pid)
    assert len(children) == 4  # redis-server, the API and two workers
    run = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick",
                                           "config": {"max_generations": 3}}).json()
    done = wait_for(lambda: (r := httpx.get(f"{base}/runs/{run['id']}").json())["status"]
                    in ("completed", "failed") and r, timeout=120)
    assert done["status"] == "completed" and done["generations_done"] == 3
    assert (tmp_path / "data" / "hne.db").exists()
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=60) == 0
    assert [pid for pid in children if _alive(pid)] == []


def test_children_die_with_a_killed_supervisor(tmp_path):
    process, _ = _start(tmp_path)
    children = _children(process.pid)
    assert len(children) == 4
    process.kill()
    process.wait()
    wait_for(lambda: not [pid for pid in children if _alive(pid)], timeout=30)
    time.sleep(0.1)


def test_up_uses_the_redis_and_database_it_is_given(tmp_path):
    from tests.backend.factories import postgres_database
    from tests.worker.factories import redis_server

    with postgres_database() as database_url, redis_server(tmp_path) as redis_url:
        port = free_port()
        env = {**os.environ, "REDIS_URL": redis_url, "DATABASE_URL": database_url}
        process = subprocess.Popen([*HNE, "up", "--port", str(port), "--workers", "1"],
                                   cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.STDOUT)
        base = f"http://127.0.0.1:{port}/api/v1"
        try:
            wait_healthy(base)
            assert len(_children(process.pid)) == 2  # the API and the worker: no own Redis
            run = httpx.post(f"{base}/runs", json={"preset": "cartpole-quick",
                                                   "config": {"max_generations": 2}}).json()
            done = wait_for(lambda: (r := httpx.get(f"{base}/runs/{run['id']}").json())
                            ["status"] in ("completed", "failed") and r, timeout=120)
            assert done["status"] == "completed"
            assert not (tmp_path / "data" / "hne.db").exists()
        finally:
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=60)
