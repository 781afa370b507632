"""``hne runs ...``: the verbs that talk to a running API through ``backend.client``
(submit, list, show, cancel / pause / resume / clone, download), one function each."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from worker.cli import fail, read_mapping, set_dotted


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def runs_verb(args: argparse.Namespace) -> int:
    import httpx

    from backend.client import ClientError, HNEClient

    client = HNEClient(args.api)
    try:
        with client:
            return _run_action(client, args)
    except ClientError as exc:
        return fail(str(exc))
    except BrokenPipeError:
        raise  # the reader of our output went away (`| head`): main() ends quietly
    except (OSError, httpx.HTTPError) as exc:
        return fail(f"cannot reach the API at {client.url} ({exc}); is `hne serve` or "
                    "`hne up` running there? (--api or HNE_API_URL name another)")


def _submit(client, args: argparse.Namespace) -> int:
    config: dict[str, Any] = read_mapping(args.config) if args.config else {}
    for item in args.set:
        key, _, value = item.partition("=")
        set_dotted(config, key, _parse_value(value))
    run = client.submit(preset=args.preset, config=config or None, name=args.name,
                        group=args.group, tags=args.tag, repeats=args.repeats)
    print(f"submitted run {run['id']} ({run['status']}): {run['name']}")
    for other in run["siblings"][1:]:
        print(f"submitted run {other}")
    return 0


def _list(client, args: argparse.Namespace) -> int:
    page = client.runs(status=args.status, env=args.env, algorithm=args.algorithm,
                       encoding=args.encoding, group=args.group, tag=args.tag, q=args.q,
                       archived=args.archived, limit=args.limit)
    for run in page["items"]:
        best = "-" if run["best_score"] is None else f"{run['best_score']:.1f}"
        print(f"{run['id']:>6} {run['status']:10s} {run['algorithm']}/{run['encoding']:7s}"
              f" {run['env_id']:22s} gen {run['generations_done']:>5} best {best:>8}"
              f"  {run['name']}")
    print(f"{len(page['items'])} of {page['total']} runs")
    return 0


def _show(client, args: argparse.Namespace) -> int:
    print(json.dumps(client.run(args.id), indent=2))
    return 0


def _control(client, args: argparse.Namespace) -> int:
    run = client.control(args.id, args.action)
    print(f"run {run['id']}: {run['status']}")
    return 0


def _download(client, args: argparse.Namespace) -> int:
    text = client.elite(args.id, args.generation)
    out = args.out or Path(f"run-{args.id}-elite.json")
    out.write_text(text)
    print(f"wrote {out} (replay it with: hne replay {out})")
    return 0


RUN_ACTIONS = {"submit": _submit, "list": _list, "show": _show, "cancel": _control,
               "pause": _control, "resume": _control, "clone": _control,
               "download": _download}


def _run_action(client, args: argparse.Namespace) -> int:
    return RUN_ACTIONS[args.action](client, args)
