"""Facts about the code's shape that a reader relies on: modules small enough to read in one
sitting (or saying why not), and contracts written once."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("backend", "worker")
MAX_LINES = 300
REASON = re.compile(r"long(er than most modules)? because|Longer than most modules", re.I)


def _modules() -> list[Path]:
    return sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def test_a_module_over_300_lines_says_why_in_its_docstring():
    long = []
    for path in _modules():
        text = path.read_text()
        if text.count("\n") > MAX_LINES and not REASON.search(ast.get_docstring(
                ast.parse(text)) or ""):
            long.append(f"{path.relative_to(ROOT)}: {text.count(chr(10))} lines")
    assert long == []


# A value another module must agree with is named once and imported (RQ keeps its key names in
# one module); these literals would be such a contract written twice. Job names: the API's
# (backend/queue.py) and the worker's own (worker/reconciling.py), each defined once there.
WRITTEN_ONCE = {"2**31 - 1": ["backend/schemas.py"],
                "7 * 24 * 3600": ["backend/telemetry.py"],
                '"worker.tasks.': ["backend/queue.py", "worker/reconciling.py"]}


def test_contracts_are_written_once():
    for literal, homes in WRITTEN_ONCE.items():
        found = [str(p.relative_to(ROOT)) for p in _modules() if literal in p.read_text()]
        assert found == homes, (literal, found)


def test_no_module_reaches_for_another_modules_private_names():
    offenders = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
                    node.module.split(".")[0] in PACKAGES):
                offenders += [f"{path.relative_to(ROOT)}: {node.module}.{a.name}"
                              for a in node.names if a.name.startswith("_")]
    assert offenders == []


def test_the_product_never_imports_the_tests_or_their_harness():
    offenders = []
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            offenders += [f"{path.relative_to(ROOT)}: {n}" for n in names
                          if n.split(".")[0] in ("tests", "harness")]
    assert offenders == []
