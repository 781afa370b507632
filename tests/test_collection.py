"""Every collected test has a node id of its own: pytest-xdist (`make test` runs two of its
processes) schedules by node id and runs one test of each, so tests sharing one were
silently never run (schemathesis gives its per-operation tests the function's id;
tests/conftest.py gives each its name's parameters)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_schemathesis_tests_are_collected_under_node_ids_of_their_own():
    listed = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         "tests/backend/test_schemathesis.py"], cwd=ROOT, capture_output=True, text=True,
        timeout=300)
    assert listed.returncode == 0, listed.stdout[-2000:] + listed.stderr[-2000:]
    ids = [line for line in listed.stdout.splitlines() if "::" in line]
    assert len(ids) >= 20 and len(set(ids)) == len(ids), ids
    assert "tests/backend/test_schemathesis.py::test_no_generated_request_gets_a_server_error" \
           "[GET /api/v1/health]" in ids
