"""``hne sweeps list | show | cancel | pause | resume``: the sweeps of a running API
(``hne sweep`` makes one)."""

from __future__ import annotations

import argparse
import json

from worker.cli.common import with_client


def register(verbs) -> None:
    sweeps = verbs.add_parser("sweeps", help="list, show or control sweeps of a running API")
    sweeps.add_argument("--api", help="the API's base URL (default $HNE_API_URL)")
    actions = sweeps.add_subparsers(dest="action", required=True)
    actions.add_parser("list", help="list sweeps")
    for action in ("show", "cancel", "pause", "resume"):
        actions.add_parser(action, help=f"{action} a sweep").add_argument("id", type=int)
    sweeps.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    def act(client) -> int:
        if args.action == "list":
            page = client.sweeps()
            for s in page["items"]:
                runs = ", ".join(f"{n} {status}" for status, n in sorted(s["runs"].items()))
                print(f"{s['id']:>5} {s['status']:10s} {s['name']}  [{runs}]")
            print(f"{len(page['items'])} of {page['total']} sweeps")
        elif args.action == "show":
            print(json.dumps(client.sweep_of(args.id), indent=2))
        else:
            sweep = client.sweep_control(args.id, args.action)
            print(f"sweep {sweep['id']}: {sweep['status']}")
        return 0

    return with_client(args.api, act)
