"""The import graph of the project's packages, read from their source with ``ast``, and the
cycles in it: what tests/test_import_cycles.py and the engine's layer test check.

Every import counts, at a module's top, inside a function or under ``if TYPE_CHECKING:``: each
is a dependency for a reader, whenever it runs. ``from pkg import name`` is an edge to the
submodule ``pkg.name`` when there is one, else to ``pkg`` (its ``__init__``); relative imports
are resolved; importing a module does not count as importing its parent packages. Imports by
string (``importlib.import_module``) are not seen: a plug-in loaded by name stays out of it.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from itertools import pairwise
from pathlib import Path

Graph = dict[str, dict[str, int]]  # module -> {module it imports: line of the first import}


def modules(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Every module under ``root``'s ``packages``, by dotted name (a package by its own)."""
    found = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def _imported(name: str, path: Path, known: dict[str, Path]) -> Iterable[tuple[str, int]]:
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, *([node.module] if node.module else [])])
            for alias in node.names:
                full = f"{base}.{alias.name}"
                yield (full if full in known else base), node.lineno


def import_graph(root: Path, packages: Iterable[str]) -> Graph:
    """Each module's imports of the other modules of ``packages`` (outside ones left out)."""
    known = modules(root, packages)
    graph: Graph = {}
    for name, path in known.items():
        edges = graph.setdefault(name, {})
        for target, line in _imported(name, path, known):
            if target in known and target != name:
                edges.setdefault(target, line)
    return graph


def _components(graph: Graph) -> list[list[str]]:
    """Tarjan's strongly connected components, iteratively (no recursion limit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        while work:
            node, successors = work[-1]
            for nxt in successors:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                    break
                if nxt in stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while not component or component[-1] != node:
                        component.append(stack.pop())
                    found.append(sorted(component))
    return found


def _shortest_cycle(graph: Graph, inside: set[str], start: str) -> list[str]:
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        step = []
        for node in frontier:
            for nxt in sorted(graph[node]):
                if nxt == start:
                    return [*paths[node], start]
                if nxt in inside and nxt not in paths:
                    paths[nxt] = [*paths[node], nxt]
                    step.append(nxt)
        frontier = step
    raise AssertionError(f"{start}'s component has no cycle through it")


def cycles(graph: Graph) -> list[list[str]]:
    """One cycle per knot of mutually importing modules, as a closed path ``[a, b, ..., a]``:
    the shortest one through the knot's first module (by name)."""
    return [_shortest_cycle(graph, set(component), component[0])
            for component in _components(graph) if len(component) > 1]


def describe(graph: Graph, cycle: list[str]) -> str:
    """``a -> b (a:3) -> a (b:7)``: the cycle, each edge with the line of its import."""
    return cycle[0] + "".join(f" -> {b} ({a}:{graph[a][b]})" for a, b in pairwise(cycle))
