"""Schemathesis over real HTTP against ``hne serve`` with a write token set.

Every check schemathesis has is on (no server error, status codes, headers and response
bodies as the OpenAPI document says, content types, rejection of invalid data, auth, ...) but
one, over the examples, coverage, fuzzing and *stateful* phases (it chains creates, cancels,
pauses, resumes and deletes by the document's links and by guessing ids), with a fixed seed.

Left out: ``positive_data_acceptance`` ("a schema-valid request must not get a 4xx"). Some of
what the API checks cannot be said in JSON Schema: a config's fields against each other
(truncation <= population), a preset with overrides, an uploaded elite whose genome must decode
with its own config, limits set by the server's settings. Those answer a correct 422 that names
the field, which that check would count as failures. The API talks to a
real Redis (no worker), so cancelling a run whose jobs are queued or cancelled already is
exercised too. The event streams are left out: a stream of a live run never ends.
"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

from backend.db import make_engine, session_factory
from backend.migrate import upgrade
from harness.processes import free_port, redis_server, stop, wait_healthy
from tests.backend.factories import evolve_into, tiny_config

SEED = 20261213
EXAMPLES = 30
# Schemathesis gives a request 10 s and counts a slower answer as a network error; a busy CI
# machine (the chaos tests on both cores) was that slow on two requests. A stall still fails.
REQUEST_TIMEOUT_S = 60
TOKEN = "schemathesis-token"
SCHEMATHESIS = os.path.join(os.path.dirname(sys.executable), "schemathesis")


def _seed_database(url: str) -> None:
    from backend import crud
    from backend.schemas import RunCreate
    from backend.settings import Settings

    upgrade(url)
    engine = make_engine(url)
    sessions = session_factory(engine)
    with sessions() as session:
        for seed in (1, 2):
            (run,) = crud.create_runs(session, RunCreate(config=tiny_config(seed=seed),
                                                         group="seeded"), Settings())
            evolve_into(sessions, run.id)
        crud.create_runs(session, RunCreate(name="queued"), Settings())
    engine.dispose()


def run_schemathesis(tmp_path, examples: int = EXAMPLES, seed: int = SEED
                     ) -> tuple[subprocess.CompletedProcess, ET.Element]:
    url = f"sqlite:///{tmp_path / 'hne.db'}"
    _seed_database(url)
    with redis_server(tmp_path) as redis_url:
        port = free_port()
        env = {**os.environ, "DATABASE_URL": url, "REDIS_URL": redis_url,
               "HNE_API_TOKEN": TOKEN}
        with (tmp_path / "serve.log").open("wb") as log:
            server = subprocess.Popen([sys.executable, "-m", "worker.cli", "serve", "--port",
                                       str(port)], env=env, stdout=subprocess.DEVNULL,
                                      stderr=log)
        try:
            wait_healthy(f"http://127.0.0.1:{port}/api/v1")
            report = tmp_path / "junit.xml"
            done = subprocess.run(
                [SCHEMATHESIS, "run", f"http://127.0.0.1:{port}/openapi.json",
                 "--header", f"Authorization: Bearer {TOKEN}", "--checks", "all",
                 "--exclude-checks", "positive_data_acceptance",
                 "--phases", "examples,coverage,fuzzing,stateful",
                 "--max-examples", str(examples), "--seed", str(seed),
                 "--exclude-path-regex", "events", "--report", "junit",
                 "--report-junit-path", str(report), "--no-color", "--workers", "1",
                 "--request-timeout", str(REQUEST_TIMEOUT_S)],
                capture_output=True, text=True, timeout=900, cwd=tmp_path)  # its cache there
        finally:
            stop(server)
    return done, ET.parse(report).getroot()


def test_schemathesis_over_http_finds_no_failure_with_every_check_on(tmp_path):
    """Near 60 s, over it on a loaded machine: every phase over every operation (30 examples
    each, the coverage phase's boundary cases and the stateful chains) through a real HTTP
    server, each request a round trip; fewer examples would leave operations' rarer branches
    unvisited by the fixed seed."""
    done, junit = run_schemathesis(tmp_path)
    assert done.returncode == 0, done.stdout[-6000:]
    assert int(junit.get("failures", 0)) == 0 and int(junit.get("errors", 0)) == 0
    assert "server error" not in done.stdout.lower()
