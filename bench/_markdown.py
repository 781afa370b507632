"""Writes a benchmark's table into docs/BENCHMARKS.md between its own markers."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "BENCHMARKS.md"
HEADER = """# Benchmarks

Every table below is written by a script in `bench/`; rerun the command above a table to
refresh it. Speeds are measured as ratios against a baseline *in the same run* on the same
machine, because the machines these run on are shared and noisy. Absolute figures are given for
orientation only.
"""


def describe_machine() -> str:
    """The CPU by name and by model (``numerics.cpu_model``: two AMD EPYC models of one name
    round HNE's factored forward differently), its cores, Python and torch."""
    from worker.numerics import cpu_model

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import torch

    return (f"{cpu} ({cpu_model()}), {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"torch {torch.__version__} ({torch.backends.cpu.get_cpu_capability()} kernels), "
            f"{torch.get_num_threads()} torch thread(s)")


def table(headers: list[str], rows: list[list[object]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


RESULTS = DOC.parent / "RESULTS.md"
RESULTS_HEADER = """# Results: DNE vs HNE vs random search

Written by `bench/study.py`: every run below went through the real system (`hne up`: the API,
an embedded Redis, the queue workers), and the statistics are the ones the dashboard's compare
page shows (`POST /api/v1/compare`). The section by `bench/hne_initial_policies.py` looks
inside the policies that evolution starts from; the one by `bench/validation_split.py`
compares the old and new defaults of elite validation at one frame budget, and the one by
`bench/interval_coverage.py` measures how often the 95% intervals cover the true mean at these
sample sizes. Rerun the command above a section to refresh it. Each study's runs are in
`docs/results/*-state.db.xz` (restore one with `bench/study.py PART --state FILE --dir DIR
--report` to recompute its section from the stored runs, training nothing).
"""


def source_commit() -> str:
    """The commit measured, ``-dirty`` when tracked files outside docs/ (which the benchmarks
    write themselves) differ from it, as ``git describe --dirty`` marks it; ``?`` outside git."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=False,
                              cwd=DOC.parent).stdout.strip()
    try:
        commit = git("rev-parse", "--short", "HEAD")
        changed = git("status", "--porcelain", "--untracked-files=no", "--", ":/",
                      ":(exclude,top)docs")
    except OSError:
        return "?"
    return f"{commit}-dirty" if commit and changed else commit or "?"


def this_command() -> str:
    return "python " + " ".join([Path(sys.argv[0]).as_posix(), *sys.argv[1:]])


def write_section(name: str, title: str, body: str, doc: Path = DOC,
                  header: str = HEADER, machine: bool = True, command: str | None = None,
                  commit: str | None = None) -> None:
    """Replace (or append) the section ``name`` of ``doc`` (docs/BENCHMARKS.md by default);
    ``command`` and ``commit``: those that measured it, when the table is drawn again later
    from saved raw figures (default: this process's)."""
    command = command or this_command()
    commit = commit or source_commit()
    start, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
    where = (f" on {describe_machine()}; 1-minute load average {os.getloadavg()[0]:.1f} when "
             "written" if machine else "")
    section = (f"{start}\n## {title}\n\n`{command}` (commit {commit}){where}.\n\n"
               f"{body.strip()}\n{end}")
    text = doc.read_text() if doc.exists() else header
    if start in text and end in text:
        before, rest = text.split(start, 1)
        _, after = rest.split(end, 1)
        text = before + section + after
    else:
        text = text.rstrip() + "\n\n" + section + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    print(section)
