"""``hne runs ...``: the verbs that talk to a running API through ``backend.client``
(submit, list, show, cancel / pause / resume / clone, download, test), one function each."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from worker.cli.common import parse_value, read_mapping, set_dotted, with_client


def register(verbs) -> None:
    runs = verbs.add_parser("runs", help="talk to a running API (HNE_API_URL, HNE_API_TOKEN)")
    runs.add_argument("--api", help="the API's base URL (default $HNE_API_URL or "
                      "http://127.0.0.1:8000)")
    actions = runs.add_subparsers(dest="action", required=True)
    submit = actions.add_parser("submit", help="submit a run")
    submit.add_argument("--preset")
    submit.add_argument("--config", type=Path, help="a JSON or YAML file of config fields")
    submit.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="one config field, e.g. --set sigma=0.02 --set env.id=Acrobot-v1")
    submit.add_argument("--name")
    submit.add_argument("--group")
    submit.add_argument("--tag", action="append", default=[])
    submit.add_argument("--repeats", type=int, default=1)
    listing = actions.add_parser("list", help="list runs")
    listing.add_argument("--name", dest="q", help="runs whose name contains this, any case")
    for key in ("status", "env", "algorithm", "encoding", "group", "tag"):
        listing.add_argument(f"--{key}")
    listing.add_argument("--limit", type=int, default=50)
    listing.add_argument("--archived", choices=("false", "true", "any"),
                         help="archived runs: hidden (false, the default), only, or any")
    for action in ("show", "cancel", "pause", "resume", "clone"):
        actions.add_parser(action, help=f"{action} a run").add_argument("id", type=int)
    download = actions.add_parser("download", help="download an elite (for hne replay)")
    download.add_argument("id", type=int)
    download.add_argument("--generation", type=int, help="default: the latest")
    download.add_argument("--out", type=Path, help="default: run-ID-elite.json")
    test = actions.add_parser("test", help="test an elite on fresh seeds (none that chose it)")
    test.add_argument("id", type=int)
    test.add_argument("--generation", type=int, help="default: the latest")
    test.add_argument("--episodes", type=int, default=30)
    test.add_argument("--wait", type=float, default=600.0, metavar="SECONDS",
                      help="wait this long for its result (0: only ask for it)")
    runs.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    return with_client(args.api, lambda client: RUN_ACTIONS[args.action](client, args))


def _submit(client, args: argparse.Namespace) -> int:
    config: dict[str, Any] = read_mapping(args.config) if args.config else {}
    for item in args.set:
        key, _, value = item.partition("=")
        set_dotted(config, key, parse_value(value))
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


def _test(client, args: argparse.Namespace) -> int:
    test = client.test(args.id, args.generation, args.episodes)
    deadline = time.monotonic() + args.wait
    while test["status"] in ("queued", "running") and time.monotonic() < deadline:
        time.sleep(0.5)
        test = client.test_of(args.id, test["id"])
    where = f"run {args.id}, generation {test['generation']}, {test['episodes']} episodes"
    if test["status"] == "completed":
        print(f"test {test['id']} ({where}): mean {test['mean']:.4g} "
              f"(validation mean {test['validation_mean']:.4g}, chosen on its own episodes)")
        return 0
    if test["status"] == "failed":
        print(f"test {test['id']} ({where}) failed: {test['error']}")
        return 1
    print(f"test {test['id']} ({where}) is {test['status']}; read it later: "
          f"GET /runs/{args.id}/tests/{test['id']}")
    return 0 if args.wait == 0 else 2


RUN_ACTIONS = {"submit": _submit, "list": _list, "show": _show, "cancel": _control,
               "pause": _control, "resume": _control, "clone": _control,
               "download": _download, "test": _test}
