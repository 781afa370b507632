"""``hne db upgrade``: apply the database migrations."""

from __future__ import annotations

import argparse


def register(verbs) -> None:
    db = verbs.add_parser("db", help="database schema")
    db.add_argument("action", choices=["upgrade"], help="upgrade: apply the migrations")
    db.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from backend.migrate import upgrade
    from backend.settings import get_settings

    url = get_settings().resolved_database_url
    upgrade(url)
    print(f"database at {url} is up to date")
    return 0
