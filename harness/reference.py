"""In-process reference runs, computed once per config and code and reused: a content-addressed
cache shared by every test process of a suite (pytest-xdist's workers too) and by later suites.

A fault test compares what the real processes stored with what ``loop.run`` gives for the
same config. That reference is the suite's single most expensive computation, and every
schedule of a config needs the same one. Its address is a hash of everything the result can
depend on: the config, every file of the engine's package (``worker/``: the code and its
data), the versions of the numeric libraries and the numerics profile (its kernels and the
CPU vendor: MKL rounds by vendor). A change to any of them is a new address, so a cached
result can never stand in for one the current code would not give; an unchanged tree reuses
it. Concurrent processes asking for one address wait on a file lock; the first computes.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import platform
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

from worker.evolution.identity import engine_digest

ROOT = Path(__file__).resolve().parents[1]
# Where the results live: outside git (.gitignore), kept between suites on one checkout.
CACHE = Path(os.environ.get("HNE_REFERENCE_CACHE", ROOT / ".cache" / "references"))
LIBRARIES = ("torch", "numpy", "gymnasium", "ale-py", "box2d", "pydantic")


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "-"


def address(config: dict, kind: str, engine: str | None = None) -> str:
    """The content address of ``kind`` (what is computed) for ``config`` on this code
    (``engine``: its ``engine_digest``)."""
    from worker.numerics import numerics_profile

    key = {"kind": kind, "config": config, "engine": engine or engine_digest(),
           "libraries": {name: _version(name) for name in LIBRARIES},
           "python": platform.python_version(), "numerics": numerics_profile()}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]


def cached(config: dict, kind: str, compute: Callable[[], dict], directory: Path = CACHE
           ) -> dict:
    """``compute()``'s JSON result for this address: read from ``directory``, or computed
    (once, under a lock that other processes wait on) and written there."""
    directory.mkdir(parents=True, exist_ok=True)
    key = address(config, kind)
    path = directory / f"{kind}-{key}.json"
    with (directory / f"{kind}-{key}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return json.loads(path.read_text())
        text = json.dumps(compute())
        partial = path.with_suffix(".partial")
        partial.write_text(text)
        partial.replace(path)  # whole or absent: a killed suite leaves no half a result
        return json.loads(text)  # as a later read gives it, whichever process computed it


def in_process(config: dict, generations: int | None = None) -> dict[str, list]:
    """What ``config``'s in-process run stores per generation (its first ``generations``, or
    all): fitness, elite validation mean, frames and elite. On one torch thread, as a worker
    plays it: the result is the same, at half the CPU, and it cannot oversubscribe a machine
    that runs the system beside it."""
    import torch

    from worker.evolution import loop
    from worker.evolution.config import RunConfig

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    reports = []
    try:
        for report in loop.run(RunConfig.model_validate(config)):
            if len(reports) == generations:
                break
            if report.kind == "generation":
                reports.append(report)
    finally:
        torch.set_num_threads(threads)
    return {"fitness": [list(r.fitness) for r in reports],
            "validation": [r.elite_validation_mean for r in reports],
            "frames": [r.frames_total for r in reports],
            "elites": [r.elite for r in reports]}
