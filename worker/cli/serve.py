"""``hne serve``: the REST API (and the dashboard), migrating the database first."""

from __future__ import annotations

import argparse
import os


def register(verbs) -> None:
    serve = verbs.add_parser("serve", help="run the REST API (migrates the database first)")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--workers", type=int, default=1,
                       help="API processes sharing the port; each has its own change feed "
                       "(backend/feed.py) and sees every change")
    serve.set_defaults(run=run)


SERVE_GRACE_S = 3


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from backend.main import create_app

    # Open event streams never end by themselves: give them a moment, not the whole stop.
    options = {"host": args.host, "port": args.port, "log_level": "info",
               "timeout_graceful_shutdown": SERVE_GRACE_S}
    if args.workers <= 1:
        uvicorn.run(create_app(), **options)
        return 0
    from backend.migrate import upgrade
    from backend.settings import get_settings

    upgrade(get_settings().resolved_database_url)  # once, not raced by every process
    os.environ["HNE_MIGRATE_ON_START"] = "false"
    uvicorn.run("backend.main:create_app", factory=True, workers=args.workers, **options)
    return 0
