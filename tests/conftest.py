"""Loaded by pytest before any test module: ``import worker`` pins torch's CPU kernels before
torch loads (see worker/numerics.py), so the suite runs with the profile workers use."""

from pathlib import Path

import pytest

import worker  # noqa: F401

HERE = Path(__file__).parent
# Tiers by what a test starts: `make test` runs them all (as CI does); `make test-fast` leaves
# out these marks, the tests that drive a real Chromium, start the system's processes
# (`hne up`, separate workers, a served API) or evolve until a task is learnt.
TIERS = {
    "browser": ("frontend/",),
    "processes": ("worker/test_chaos.py", "worker/test_up.py", "worker/test_queue.py",
                  "worker/test_supervision.py", "worker/test_cli.py",
                  "backend/test_schemathesis_http.py", "backend/test_client_cli.py"),
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        where = Path(item.fspath).resolve().relative_to(HERE).as_posix()
        for mark, prefixes in TIERS.items():
            if where.startswith(prefixes):
                item.add_marker(mark)
