"""``hne presets``: the named starting configs."""

from __future__ import annotations

import argparse


def register(verbs) -> None:
    verbs.add_parser("presets", help="list the presets").set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from worker.evolution.presets import PRESETS

    for preset in PRESETS.values():
        print(f"{preset.name:22s} {preset.description} {preset.validation_split}")
    return 0
