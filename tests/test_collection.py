"""Every collected test has a node id of its own: pytest-xdist (`make test` runs two of its
processes) schedules by node id and runs one test of each, so tests sharing one were
silently never run (schemathesis gives its per-operation tests the function's id;
tests/conftest.py gives each its name's parameters)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import COLLECTED

ROOT = Path(__file__).resolve().parents[1]
MODULE = "tests/backend/test_schemathesis.py"


def _collected_ids(config: pytest.Config) -> list[str]:
    """The schemathesis module's node ids as this session collected them (each pytest-xdist
    process collects the whole suite, so `make test` has them already; tests/conftest.py
    keeps them from before `-k` or `-m`); where this session did not collect the module (this
    file run alone), a collection of it in a fresh pytest."""
    ids = [node for node in config.stash.get(COLLECTED, []) if node.startswith(MODULE + "::")]
    if ids:
        return ids
    listed = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         MODULE], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert listed.returncode == 0, listed.stdout[-2000:] + listed.stderr[-2000:]
    return [line for line in listed.stdout.splitlines() if "::" in line]


def test_schemathesis_tests_are_collected_under_node_ids_of_their_own(request):
    ids = _collected_ids(request.config)
    assert len(ids) >= 20 and len(set(ids)) == len(ids), ids
    assert f"{MODULE}::test_no_generated_request_gets_a_server_error" \
           "[GET /api/v1/health]" in ids
