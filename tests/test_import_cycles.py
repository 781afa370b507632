"""No import circle in the product's packages: each module can be read after the ones it
imports, and the engine's config (data) never needs the algorithms it names. The check sees
every import (top, function, TYPE_CHECKING): tests/import_graph.py."""

from __future__ import annotations

from pathlib import Path

from tests.import_graph import cycles, describe, import_graph

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("backend", "worker", "harness")


def test_backend_worker_and_harness_import_no_module_that_imports_them_back():
    graph = import_graph(ROOT, PACKAGES)
    assert {"worker.evolution.config.run", "backend.main", "harness.reference"} <= set(graph)
    found = [describe(graph, cycle) for cycle in cycles(graph)]
    assert found == [], "import cycles:\n" + "\n".join(found)


def _plant(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


# a imports b at its top, b imports c inside a function, c imports a for its annotations only.
PLANTED = {
    "pkg/__init__.py": "",
    "pkg/a.py": "from . import b\n",
    "pkg/b.py": "def later():\n    from .c import thing\n    return thing\n",
    "pkg/c.py": "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n"
                "    from pkg.a import b\n\nthing = 1\n",
}


def test_the_check_finds_a_cycle_closed_by_function_and_type_checking_imports(tmp_path):
    _plant(tmp_path, PLANTED)
    graph = import_graph(tmp_path, ["pkg"])
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.c", "pkg.a"]]
    assert describe(graph, cycles(graph)[0]) == (
        "pkg.a -> pkg.b (pkg.a:1) -> pkg.c (pkg.b:2) -> pkg.a (pkg.c:4)")


def test_the_check_passes_a_package_whose_imports_go_one_way(tmp_path):
    _plant(tmp_path, {**PLANTED, "pkg/c.py": "thing = 1\n",
                      "pkg/d.py": "from pkg import a, c\nfrom . import thing_in_init\n"})
    graph = import_graph(tmp_path, ["pkg"])
    assert graph["pkg.d"] == {"pkg.a": 1, "pkg.c": 1, "pkg": 2}  # a name, not a module: pkg
    assert cycles(graph) == []
