"""`hne serve` and the `hne runs` verbs over real HTTP, and the Python client."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from backend.client import ClientError, HNEClient
from backend.db import make_engine, session_factory
from harness.processes import free_port, wait_healthy
from tests.backend.factories import evolve_into, tiny_config

HNE = [sys.executable, "-m", "worker.cli"]
TOKEN = "t0ken"


@pytest.fixture
def server(tmp_path):
    """`hne serve` on a free port with a SQLite file and a write token."""
    port = free_port()
    url = f"sqlite:///{tmp_path / 'hne.db'}"
    env = {**os.environ, "DATABASE_URL": url, "HNE_API_TOKEN": TOKEN}
    process = subprocess.Popen([*HNE, "serve", "--port", str(port)], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(f"{base}/api/v1", timeout=60)
    except AssertionError:
        process.kill()
        raise AssertionError(process.stderr.read().decode()) from None
    yield base, url
    process.terminate()
    process.wait(timeout=30)


def _hne(base: str, *args: str, token: str = TOKEN, cwd: Path | None = None):
    env = {**os.environ, "HNE_API_URL": base, "HNE_API_TOKEN": token}
    return subprocess.run([*HNE, *args], capture_output=True, text=True, env=env, timeout=120,
                          cwd=cwd)


def test_runs_verbs_submit_list_show_control_and_download(server, tmp_path):
    base, url = server
    config_file = tmp_path / "tiny.json"
    config_file.write_text(json.dumps(tiny_config()))
    first = _hne(base, "runs", "submit", "--config", str(config_file), "--name", "results")
    assert first.returncode == 0 and "submitted run 1" in first.stdout, first.stderr
    submitted = _hne(base, "runs", "submit", "--preset", "cartpole-quick", "--set",
                     "sigma=0.02", "--set", "env.id=Acrobot-v1", "--name", "cli", "--repeats",
                     "2")
    assert submitted.returncode == 0, submitted.stderr
    assert submitted.stdout.count("submitted run") == 2
    listed = _hne(base, "runs", "list", "--env", "Acrobot-v1")
    assert "2 of 2 runs" in listed.stdout
    named = _hne(base, "runs", "list", "--name", "RESULTS")
    assert "1 of 1 runs" in named.stdout and "results" in named.stdout
    shown = json.loads(_hne(base, "runs", "show", "2").stdout)
    assert shown["config"]["sigma"] == 0.02 and shown["config"]["env"]["id"] == "Acrobot-v1"
    assert "run 3: cancelled" in _hne(base, "runs", "cancel", "3").stdout

    # A worker stores the results of run 1 in the shared database; the API serves them.
    results = json.loads(_hne(base, "runs", "show", "1").stdout)
    engine = make_engine(url)
    assert results["status"] == "queued"
    evolve_into(session_factory(engine), 1)
    engine.dispose()
    out = tmp_path / "elite.json"
    downloaded = _hne(base, "runs", "download", "1", "--out", str(out))
    assert downloaded.returncode == 0, downloaded.stderr
    assert json.loads(out.read_text())["format"] == "hne-elite"
    replay = subprocess.run([*HNE, "replay", str(out)], capture_output=True, text=True,
                            timeout=120)
    assert "matches the recorded validation returns" in replay.stdout, replay.stdout
    # A test of an earlier generation's elite on fresh seeds, played by the API (no queue).
    tested = _hne(base, "runs", "test", "1", "--generation", "1", "--episodes", "4")
    assert tested.returncode == 0, tested.stdout + tested.stderr
    assert "test 1 (run 1, generation 1, 4 episodes): mean " in tested.stdout, tested.stdout
    again = _hne(base, "runs", "test", "1", "--generation", "1", "--episodes", "4")
    assert again.stdout == tested.stdout  # the one test of (run 1, generation 1, 4 episodes)


def test_runs_verbs_report_api_errors_with_the_field(server):
    base, _ = server
    bad = _hne(base, "runs", "submit", "--set", "sigma=-1")
    assert bad.returncode == 2 and "config.sigma" in bad.stderr
    unauthorised = _hne(base, "runs", "submit", token="wrong")
    assert unauthorised.returncode == 2 and "Authorization" in unauthorised.stderr
    missing = _hne(base, "runs", "show", "999")
    assert missing.returncode == 2 and "HTTP 404" in missing.stderr
    # `hne runs list | head -1`: a reader that stops reading is no error (it printed a
    # broken-pipe traceback and exited 2). Here the reader is gone before the first line.
    env = {**os.environ, "HNE_API_URL": base, "HNE_API_TOKEN": TOKEN}
    listing = subprocess.Popen([*HNE, "runs", "list"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, env=env)
    listing.stdout.close()
    _, stderr = listing.communicate(timeout=120)
    assert (listing.returncode, stderr.decode()) == (0, "")


def test_runs_verbs_say_when_the_api_is_unreachable():
    url = f"http://127.0.0.1:{free_port()}"
    done = _hne(url, "runs", "list")
    assert done.returncode == 2 and f"cannot reach the API at {url} " in done.stderr


def test_client_raises_client_errors_naming_fields(server):
    base, _ = server
    with HNEClient(base, token=TOKEN) as client:
        assert client.health()["status"] == "ok"
        with pytest.raises(ClientError) as info:
            client.submit(config={"population_size": 1})
    assert info.value.status == 422 and info.value.fields[0][0] == "config.population_size"


def test_sweep_verbs_check_create_list_show_and_cancel_a_sweep(server):
    base, _ = server
    grid = ["--preset", "cartpole-quick", "--set", "max_generations=2",
            "--set", "sigma=0.02,0.1", "--set", "truncation=3,4", "--seeds", "2",
            "--parallel", "1", "--name", "cli sweep"]
    checked = _hne(base, "sweep", *grid, "--check")
    assert checked.returncode == 0, checked.stderr
    assert "point 3: sigma=0.1, truncation=4" in checked.stdout
    assert "4 points × seeds = 8 runs" in checked.stdout
    assert _hne(base, "sweeps", "list").stdout.strip() == "0 of 0 sweeps"  # a check makes none
    made = _hne(base, "sweep", *grid)
    assert made.returncode == 0 and "sweep 1: cli sweep (running)" in made.stdout, made.stderr
    assert f"{base}/#/sweeps/1" in made.stdout
    listed = _hne(base, "sweeps", "list")
    assert "cli sweep  [1 queued, 7 waiting]" in listed.stdout
    shown = json.loads(_hne(base, "sweeps", "show", "1").stdout)
    assert shown["points"][0]["values"] == {"sigma": 0.02, "truncation": 3}
    cancelled = _hne(base, "sweeps", "cancel", "1")
    assert cancelled.stdout.strip() == "sweep 1: cancelled"
    refused = _hne(base, "sweep", "--preset", "cartpole-quick", "--set", "seed=1,2")
    assert refused.returncode == 2
    assert "fields.0.field: the seed is not swept" in refused.stderr
    listed = _hne(base, "sweep", "--preset", "cartpole-hne", "--set", "hyper.sizing=explicit",
                  "--set", "hyper.hidden_sizes=[16,16]", "--set", "hyper.z_dim=4,8", "--check")
    assert listed.returncode == 0, listed.stderr
    assert [line for line in listed.stdout.splitlines() if line.startswith("point ")] == [
        "point 0: hyper.z_dim=4", "point 1: hyper.z_dim=8"]  # [16,16] is one value
    drawn = _hne(base, "sweep", "--preset", "cartpole-quick", "--draw", "sigma=0.01:0.1:log",
                 "--samples", "3", "--sweep-seed", "4", "--check")
    assert drawn.returncode == 0 and drawn.stdout.count("point ") == 3, drawn.stderr
