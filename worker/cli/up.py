"""``hne up``: the whole system on this machine (embedded Redis, SQLite, the API, workers)."""

from __future__ import annotations

import argparse


def register(verbs) -> None:
    up = verbs.add_parser("up", help="run the whole system here: embedded Redis, SQLite, the "
                          "API and one worker per core")
    up.add_argument("--port", type=int, default=8000)
    up.add_argument("--host", default="127.0.0.1")
    up.add_argument("--workers", type=int, help="default: one per core")
    up.add_argument("--bf16-workers", type=int, default=0,
                    help="also start this many `worker --numerics bf16` (a CPU with AMX)")
    up.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from worker.up import up

    return up(args.port, args.workers, args.host, bf16_workers=args.bf16_workers)
