"""Loaded by pytest before any test module: ``import worker`` pins torch's CPU kernels before
torch loads (see worker/numerics.py), so the suite runs with the profile workers use."""

import os
from collections import Counter
from pathlib import Path

import pytest

import worker  # noqa: F401

HERE = Path(__file__).parent
# Tiers by what a test starts: `make test` runs them all (as CI does); `make test-fast` leaves
# out these marks, the tests that drive a real Chromium, start the system's processes
# (`hne up`, separate workers, served APIs), play Atari episodes through the ALE (seconds
# each) or evolve until a task is learnt (`slow`, marked in their modules). An entry is a
# file, or a file and the start of a test's name.
TIERS = {
    "browser": ("frontend/",),
    "processes": ("worker/test_chaos.py", "worker/test_hosts.py", "worker/test_engine_guard.py",
                  "worker/test_up.py", "worker/test_queue.py", "worker/test_supervision.py",
                  "worker/test_cli.py", "worker/test_webhooks.py",
                  "backend/test_schemathesis_http.py", "backend/test_client_cli.py",
                  "worker/test_bf16_workers.py::test_bf16_runs_play_on_bf16_workers_only",
                  "backend/test_streams.py::test_a_generation_stored_by_a_worker_process",
                  "backend/test_streams.py::test_streams_over_the_cap",
                  "backend/test_api_player.py::test_a_replay_whose_api_is_killed",
                  "test_collection.py"),
    "atari": ("evolution/test_atari.py", "evolution/test_ale_vector.py"),
}
# The longest tests first: pytest-xdist hands tests to its processes in this order (the
# browser group, which shares one `hne up` and one Chromium, as one unit ahead of all), so
# the last minutes are not one process playing a long test while the other idles. Files not
# named keep their place after these; a file's own tests keep their order.
FIRST = ("worker/test_chaos.py", "backend/test_compare_environments.py",
         "evolution/test_learning.py", "worker/test_hosts.py", "worker/test_queue.py",
         "worker/test_bf16_workers.py", "worker/test_up.py", "worker/test_supervision.py")


def pytest_configure(config: pytest.Config) -> None:
    """In each pytest-xdist process (`make test` runs two on two cores): one torch thread, as
    a worker plays a chunk (worker/runner.py). Two processes of two threads each would
    oversubscribe the cores; results are the same on one thread (a worker's are)."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import torch

        torch.set_num_threads(1)


def _where(item: pytest.Item) -> str:
    return Path(item.fspath).resolve().relative_to(HERE).as_posix()


def _unique_node_ids(items: list[pytest.Item]) -> None:
    """pytest-xdist schedules tests by node id and runs one test of each id: schemathesis
    gives all its per-operation tests one id (the function's), so under xdist 27 of its 28
    tests were silently never run. Each such test takes the parameters its name carries;
    an id still shared after that stops the session, naming it."""
    counts = Counter(item.nodeid for item in items)
    for item in items:
        if counts[item.nodeid] > 1 and "[" in item.name and not item.nodeid.endswith("]"):
            if hasattr(item, "_id"):  # pytest 9: a NodeId, as pytest gives a plain test
                item._id = item.parent.id.child(item.name)
            else:  # pytest 8
                item._nodeid = f"{item.parent.nodeid}::{item.name}"
    shared = [node for node, n in Counter(item.nodeid for item in items).items() if n > 1]
    if shared:
        raise pytest.UsageError(f"tests share a node id (xdist would run one of each): {shared}")


# Every node id this session collected, before `-k` or `-m` leaves any out (this hook runs
# ahead of theirs): tests/test_collection.py reads it.
COLLECTED = pytest.StashKey[list[str]]()


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    _unique_node_ids(items)
    config.stash[COLLECTED] = [item.nodeid for item in items]
    for item in items:
        where = _where(item)
        for mark, prefixes in TIERS.items():
            if f"{where}::{item.name}".startswith(prefixes):
                item.add_marker(mark)
        if where.startswith(TIERS["browser"]):
            item.add_marker(pytest.mark.xdist_group("browser"))
    items.sort(key=lambda item: FIRST.index(w) if (w := _where(item)) in FIRST else len(FIRST))


# -- the suite's budget: what the long tests cost, printed on every run -----------------------

LONG_S = 60.0  # a test that takes longer says in its docstring why (issue 53)
_SPENT: dict[str, float] = {}
_DOCS: dict[str, str] = {}


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """The test's docstring travels with its report (user_properties cross pytest-xdist's
    processes; the controller, which prints the summary, collects nothing itself)."""
    report = yield
    if report.when == "call":
        function = getattr(item, "function", None)
        report.user_properties.append(("doc", (function.__doc__ or "") if function else ""))
    return report


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Each test's setup, call and teardown added up (in the pytest-xdist controller too,
    which receives every process's reports)."""
    _SPENT[report.nodeid] = _SPENT.get(report.nodeid, 0.0) + report.duration
    for name, value in report.user_properties:
        if name == "doc":
            _DOCS[report.nodeid] = value


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    """After pytest's slowest-25: the tests over ``LONG_S`` and their sum, so that the share
    of the budget they take shows in every run; any of them whose docstring does not say why
    it needs that long is named."""
    if not _SPENT:
        return
    long = sorted(((s, node) for node, s in _SPENT.items() if s > LONG_S), reverse=True)
    write = terminalreporter.write_line
    terminalreporter.section(f"tests over {LONG_S:.0f} s")
    write(f"{len(long)} of {len(_SPENT)} tests took over {LONG_S:.0f} s: "
          f"{sum(s for s, _ in long):.1f} s of the {sum(_SPENT.values()):.1f} s all tests took "
          "(setup, call and teardown, summed over the processes)")
    for seconds, node in long:
        unexplained = "" if "60 s" in _DOCS.get(node, "") else "  (its docstring does not say why)"
        write(f"{seconds:8.1f} s  {node}{unexplained}")
