"""``hne worker``: one queue worker, on this machine or another one with the same URLs."""

from __future__ import annotations

import argparse

from worker.cli.common import fail


def register(verbs) -> None:
    work = verbs.add_parser("worker", help="run one queue worker (REDIS_URL, DATABASE_URL)")
    work.add_argument("--redis-url", help="default: $REDIS_URL")
    work.add_argument("--database-url", help="default: $DATABASE_URL or ./data/hne.db")
    work.add_argument("--name", help="a slot name (default: the host); each process adds its "
                      "pid and a random tag, so that a restart is a new incarnation")
    work.add_argument("--burst", action="store_true", help="quit when the queue is empty")
    work.add_argument("--numerics", choices=["pinned", "bf16"],
                      help="process profile: pinned (default) runs legacy and fp32 runs; bf16 "
                      "(a CPU with AMX) runs only bf16 runs, from their own queue")
    work.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.numerics:
        from worker.numerics import use_process_profile

        use_process_profile(args.numerics)  # before torch loads: it picks kernels then
    if args.numerics == "bf16":
        from worker.evolution.exceptions import NumericsUnavailableError
        from worker.evolution.policies import require_bf16

        try:
            require_bf16()
        except NumericsUnavailableError as exc:
            return fail(f"hne worker --numerics bf16: {exc}")
    from backend.settings import get_settings
    from worker.runner import run_worker

    overrides = {k: v for k, v in (("redis_url", args.redis_url),
                                   ("database_url", args.database_url)) if v}
    settings = get_settings().model_copy(update=overrides)
    run_worker(settings, name=args.name, burst=args.burst)
    from worker import tasks

    refused = tasks.context().refused  # its engine is not the head's (worker/engine_guard.py)
    return fail(refused) if refused else 0
