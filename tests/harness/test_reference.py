"""The fault tests' in-process references are computed once per config and code and reused
(harness/reference.py): a reuse must never stand in for a result the current code would not
give, and processes asking at once must compute it once."""

from __future__ import annotations

import shutil
import threading
import time
from pathlib import Path

from harness.reference import ROOT, address, cached, engine_digest


def test_a_reference_is_computed_once_and_read_back_equal(tmp_path):
    calls = []
    result = {"fitness": [[0.1, 1e-17, 2.5]], "elites": [{"seeds": [3, 4]}]}

    def compute():
        calls.append(1)
        return result

    first = cached({"seed": 1}, "test", compute, directory=tmp_path)
    again = cached({"seed": 1}, "test", compute, directory=tmp_path)
    assert first == again == result and len(calls) == 1
    assert len(list(tmp_path.glob("test-*.json"))) == 1


def test_another_config_is_another_address_and_is_computed_anew(tmp_path):
    assert address({"seed": 1}, "test") != address({"seed": 2}, "test")
    assert address({"seed": 1}, "test") != address({"seed": 1}, "other")
    results = [cached({"seed": s}, "test", lambda s=s: {"seed": s}, directory=tmp_path)
               for s in (1, 2)]
    assert results == [{"seed": 1}, {"seed": 2}]


def test_an_edit_to_any_file_of_the_engine_is_a_new_address(tmp_path):
    package = tmp_path / "worker"
    shutil.copytree(ROOT / "worker" / "evolution", package / "evolution",
                    ignore=shutil.ignore_patterns("__pycache__"))
    before = engine_digest(package)
    (package / "evolution" / "__pycache__").mkdir(exist_ok=True)
    (package / "evolution" / "__pycache__" / "x.pyc").write_bytes(b"bytecode")
    assert engine_digest(package) == before  # bytecode is no part of the code
    data = package / "evolution" / "episode_priors.json"
    data.write_text(data.read_text() + " ")
    assert engine_digest(package) != before
    assert address({}, "test", engine_digest(package)) != address({}, "test", before)


def test_processes_asking_at_once_wait_for_one_computation(tmp_path):
    calls, results = [], []

    def compute():
        calls.append(1)
        time.sleep(0.3)
        return {"value": 7}

    threads = [threading.Thread(target=lambda: results.append(
        cached({}, "test", compute, directory=tmp_path))) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=30)
    assert results == [{"value": 7}] * 3 and len(calls) == 1
    assert not list(Path(tmp_path).glob("*.partial"))
