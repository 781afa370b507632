"""What several verbs share: the error line, reading a config file, dotted field names and
re-running a command under another numerics profile."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

CLI_MODULE = "worker.cli"  # what ``python -m`` runs: the system's own processes start so


def fail(message: str) -> int:
    print(f"hne: error: {message}", file=sys.stderr)
    return 2


def format_validation(exc) -> str:
    from worker.evolution.config import config_errors

    lines = [f"{e['field'] or 'config'}: {e['message']}" for e in config_errors(exc)]
    return "invalid config:\n  " + "\n  ".join(lines)


def read_mapping(path: Path) -> dict[str, Any]:
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        data = yaml.safe_load(text)
    else:
        data = json.loads(text)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of config fields")
    return data


def in_profile_of(numerics: str, args: argparse.Namespace) -> int | None:
    """Run this command again in a child of the process profile that ``numerics`` needs, and
    return its exit code; None when this process has that profile. torch chose its kernels
    when it loaded, so a process cannot change profile (worker/numerics.py)."""
    import subprocess

    from worker.numerics import process_mismatch, profile_environment

    wanted = process_mismatch(numerics)
    if wanted is None:
        return None
    print(f"numerics {numerics!r}: running under the {wanted} process profile", file=sys.stderr)
    return subprocess.call([sys.executable, "-m", CLI_MODULE, *args.argv],
                           env=profile_environment(wanted))


def set_dotted(tree: dict[str, Any], key: str, value: Any) -> None:
    """``tree`` with ``value`` at the dotted ``key`` ("env.id"), nested dicts made on the way:
    how `hne evolve`'s flags and `hne runs submit --set` name config fields."""
    *parents, leaf = key.split(".")
    for part in parents:
        tree = tree.setdefault(part, {})
    tree[leaf] = value
