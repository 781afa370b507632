"""What a result depends on besides its config and genomes: the worker's code and the numeric
libraries it runs on, as one comparable identity.

A worker host installed from another version of the project would play the same genomes to
other numbers, and store them beside this head's (a chunk stored by one engine and gathered
with chunks of another). The head records its identity (``hne serve``,
backend/crud/deployment.py); a worker whose own differs refuses to work (worker/tasks.py).
Torch-free, so that the API process can compute it: it reads files and package metadata only.
"""

from __future__ import annotations

import hashlib
from importlib import metadata
from pathlib import Path

# The whole worker package, not the engine's alone: how a worker chunks and gathers a phase,
# and which kernels it pins (worker/numerics.py), are part of its results too.
ENGINE = Path(__file__).resolve().parents[1]
LIBRARIES = ("hne-lab", "torch", "numpy", "gymnasium", "ale-py", "minatar", "mujoco")


def engine_digest(package: Path = ENGINE) -> str:
    """Every file of ``package`` (the worker's), by path and content (bytecode caches left
    out)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            digest.update(path.relative_to(package).as_posix().encode() + b"\0")
            digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "-"


def engine_identity() -> dict[str, str]:
    """The engine's digest and the versions of the libraries results depend on."""
    return {"engine": engine_digest()[:16], **{name: _version(name) for name in LIBRARIES}}


def identity_differences(head: dict[str, str], here: dict[str, str]) -> dict[str, tuple]:
    """The entries in which two identities differ, as (head, here)."""
    return {key: (head.get(key), here.get(key)) for key in sorted(set(head) | set(here))
            if head.get(key) != here.get(key)}
