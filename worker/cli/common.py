"""What several verbs share: the error line, reading a config file, dotted field names and
re-running a command under another numerics profile."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from worker.evolution.config import set_dotted

__all__ = ["CLI_MODULE", "fail", "format_validation", "in_profile_of", "parse_value",
           "read_mapping", "set_dotted", "with_client"]

CLI_MODULE = "worker.cli"  # what ``python -m`` runs: the system's own processes start so


def fail(message: str) -> int:
    print(f"hne: error: {message}", file=sys.stderr)
    return 2


def format_validation(exc) -> str:
    from worker.evolution.config import config_errors

    lines = [f"{e['field'] or 'config'}: {e['message']}" for e in config_errors(exc)]
    return "invalid config:\n  " + "\n  ".join(lines)


def parse_value(text: str) -> Any:
    """A flag's value as JSON where it is JSON (0.1, true, "x"), else the text itself."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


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


def with_client(url: str | None, action) -> int:
    """``action(client)`` on an API client of ``url`` (default $HNE_API_URL), its errors
    said in one line: what the API refused, or that it cannot be reached."""
    import httpx

    from backend.client import ClientError, HNEClient

    client = HNEClient(url)
    try:
        with client:
            return action(client)
    except ClientError as exc:
        return fail(str(exc))
    except BrokenPipeError:
        raise  # the reader of our output went away (`| head`): main() ends quietly
    except (OSError, httpx.HTTPError) as exc:
        return fail(f"cannot reach the API at {client.url} ({exc}); is `hne serve` or "
                    "`hne up` running there? (--api or HNE_API_URL name another)")
