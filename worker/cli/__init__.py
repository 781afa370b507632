"""The ``hne`` command line: one module per verb in this package, each with ``register``
(its parser, flags and help) and ``run``; ``build_parser`` finds them, so a new verb is one new
module. Each verb imports what it needs when it runs, so ``hne --help`` stays instant and no
verb pays for another's dependencies; ``common.py`` holds the few helpers verbs share."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from types import ModuleType

NOT_VERBS = {"common", "__main__"}


def verb_modules() -> list[ModuleType]:
    """This package's verb modules, by name (the order ``hne --help`` lists them in)."""
    names = sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name not in NOT_VERBS)
    return [importlib.import_module(f"{__name__}.{name}") for name in names]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hne", description="HNE Lab: deep neuroevolution.")
    verbs = parser.add_subparsers(dest="verb", required=True)
    for module in verb_modules():
        module.register(verbs)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `hne runs list | head -1`: the reader stopped reading, which is no error of ours.
        # Python's recipe (docs: "Note on SIGPIPE"): point stdout at devnull so that the
        # interpreter's own flush at exit does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
