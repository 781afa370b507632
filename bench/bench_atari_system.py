"""Frostbite through the whole system: `hne up` with 1 and 2 workers, today's code against a
checkout of an earlier commit, in one run on one machine.

Each configuration starts `hne up --workers W` in a directory of its own (embedded Redis and
SQLite), submits the same Deep GA run through the REST API with fields both versions know (so
each uses its own defaults for new runs: the old code gymnasium and one batched product, the new
code ALE's vector env and the fp32 numerics) and waits for it to finish. Training frames/s is
the run's frames (validation included) over the time from its start to its end. Where the
CPU has AMX, today's code is measured a third time with bf16 workers only (`hne up --workers 0
--bf16-workers W`) on the same run with ``numerics: bf16``.

With ``--hne`` it measures the same run with ``encoding: hyper`` instead (issue 32), this code
(``hyper.forward: factored`` for new runs) against a baseline whose HNE materialised the
policy, with DNE on this code in the same session as the reference, into a section of its own.

Usage: python bench/bench_atari_system.py [baseline commit] [generations]
       python bench/bench_atari_system.py --hne [baseline commit] [generations]
       python bench/bench_atari_system.py --report   (the table from the last raw figures)
       python bench/bench_atari_system.py --report-hne   (the HNE section alone, likewise)
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import json
import os
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path

import httpx
from _trees import checkout

from harness.processes import free_port, stop, wait_for, wait_healthy
from worker.numerics import cpu_has_amx

from _markdown import source_commit, table, this_command, write_section

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "docs" / "results" / "atari-system.json"
RAW_HNE = ROOT / "docs" / "results" / "atari-system-hne.json"
HNE_GOAL = 2.0  # HNE frames/s per worker, this code ÷ the materialising baseline
HNE_BASELINE = "c01d6e7"  # main before hyper.forward: HNE materialised every weight
GOAL = 2.0  # frames/s per worker, new ÷ old
UBER_PER_CORE = 386  # Such et al.: 1B frames in ~1 h on 720 cores
DEFAULT_BASELINE = "fc8d5a1"


def run_body(generations: int, bf16: bool = False, hne: bool = False) -> dict:
    return {"name": "bench-atari-system", "config": {
        "env": {"id": "ALE/Frostbite-v5", "sticky_actions": True, "max_episode_frames": 4000},
        "population_size": 64, "truncation": 8, "sigma": 0.005, "max_generations": generations,
        "chunk_size": 32, "eval_slots": 16, "seed": 5, **({"numerics": "bf16"} if bf16 else {}),
        **({"encoding": "hyper"} if hne else {})}}


@contextmanager
def system(tree: Path, workers: int, directory: Path, bf16: bool = False):
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k not in ("REDIS_URL", "DATABASE_URL")}
    env["PYTHONPATH"] = str(tree)  # ahead of the editable install of this checkout
    log = (directory / "up.log").open("wb")
    pools = ["--workers", "0", "--bf16-workers", str(workers)] if bf16 else [
        "--workers", str(workers)]
    process = subprocess.Popen([sys.executable, "-m", "worker.cli", "up", "--port", str(port),
                                *pools], cwd=directory, env=env,
                               stdout=log, stderr=subprocess.STDOUT)
    try:
        wait_healthy(f"http://127.0.0.1:{port}/api/v1", timeout=120)
        with httpx.Client(base_url=f"http://127.0.0.1:{port}/api/v1", timeout=30) as client:
            yield client
    finally:
        stop(process, timeout=60)
        log.close()


def measure(tree: Path, workers: int, generations: int, bf16: bool = False,
            hne: bool = False) -> dict:
    body = run_body(generations, bf16, hne)
    with tempfile.TemporaryDirectory() as tmp, system(tree, workers, Path(tmp), bf16) as api:
        created = wait_for(lambda: (r := api.post("/runs", json=body))
                           .status_code != 422 and r, timeout=120)  # bf16: its workers start
        assert created.status_code == 201, created.text
        run_id = created.json()["id"]
        run = wait_for(lambda: (r := api.get(f"/runs/{run_id}").json())["status"]
                       in ("completed", "failed", "cancelled") and r, timeout=3600)
        assert run["status"] == "completed", run
        wall = (datetime.fromisoformat(run["finished_at"])
                - datetime.fromisoformat(run["started_at"])).total_seconds()
        return {"workers": workers, "frames": run["frames_total"], "wall_s": wall,
                "fps": run["frames_total"] / wall,
                "backend": run["config"]["env"].get("backend", "(field absent: gymnasium)"),
                "numerics": run["config"].get("numerics", "(field absent: legacy)"),
                "forward": run["config"].get("hyper", {}).get(
                    "forward", "(field absent: materialised)") if hne else "—"}


def main() -> None:
    if sys.argv[1:] == ["--report-hne"]:  # the HNE section again from its raw figures
        report_hne(json.loads(RAW_HNE.read_text()))
        return
    if sys.argv[1:] == ["--report"]:  # the table again from the last run's raw figures
        report(json.loads(RAW.read_text()))
        if RAW_HNE.exists():
            report_hne(json.loads(RAW_HNE.read_text()))
        return
    if sys.argv[1:2] == ["--hne"]:
        return main_hne(sys.argv[2:])
    baseline = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_BASELINE
    generations = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    results: dict = {"baseline": baseline, "generations": generations, "old": [], "new": [],
                     "bf16": [], "cores": os.cpu_count() or 1, "command": this_command(),
                     "commit": source_commit()}
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = checkout(baseline, Path(tmp) / "old")
        for workers in (1, 2):
            results["old"].append(measure(old_tree, workers, generations))
            results["new"].append(measure(ROOT, workers, generations))
            if cpu_has_amx():
                results["bf16"].append(measure(ROOT, workers, generations, bf16=True))
    RAW.parent.mkdir(parents=True, exist_ok=True)
    RAW.write_text(json.dumps(results, indent=2))
    report(results)


def main_hne(args: list[str]) -> None:
    baseline = args[0] if args else HNE_BASELINE
    generations = int(args[1]) if len(args) > 1 else 1
    results: dict = {"baseline": baseline, "generations": generations, "rows": [],
                     "cores": os.cpu_count() or 1, "command": this_command(),
                     "commit": source_commit()}
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = checkout(baseline, Path(tmp) / "old")
        for workers in (1, 2):
            for code, tree, hne in ((f"`{baseline}`", old_tree, True),
                                    ("this commit", ROOT, True), ("this commit", ROOT, False)):
                results["rows"].append({"code": code, "encoding": "hyper" if hne else "direct",
                                        **measure(tree, workers, generations, hne=hne)})
    RAW_HNE.parent.mkdir(parents=True, exist_ok=True)
    RAW_HNE.write_text(json.dumps(results, indent=2))
    report_hne(results)


def report_hne(results: dict) -> None:
    cores, rows = results["cores"], []
    for workers in (1, 2):
        measured = [r for r in results["rows"] if r["workers"] == workers]
        for r in measured:
            rows.append([r["code"], workers, r["encoding"], r["forward"], f"{r['frames']:,}",
                         f"{r['wall_s']:.0f}", f"{r['fps']:,.0f}", f"{r['fps'] / workers:,.0f}",
                         f"{r['fps'] / cores:,.0f}", ""])
        old, new, dne = measured
        ratio = new["fps"] / old["fps"]
        rows.append([f"HNE, new ÷ old, {workers} worker{'s' if workers > 1 else ''}", workers,
                     "", "", "", "", "", f"**{ratio:.2f}×**", "",
                     "yes" if ratio >= HNE_GOAL else "no"])
        rows.append([f"HNE ÷ DNE, this commit, {workers} worker{'s' if workers > 1 else ''}",
                     workers, "", "", "", "", "", f"**{new['fps'] / dne['fps']:.2f}×**", "", ""])
    body = table(["code", "workers", "encoding", "hyper.forward", "training frames", "wall s",
                  "frames/s", "frames/s per worker", f"frames/s per core ({cores} cores)",
                  f"goal ≥ {HNE_GOAL}×"], rows)
    body += ("\n\nThe run of the section above with `encoding: hyper` (the default H for the "
             "Nature-DQN: linear, z 32 → 128 → 128 → 256), on the baseline, whose HNE "
             "materialised every generated weight, and on this commit, whose new runs get "
             "`hyper.forward: factored`; DNE on this commit in the same session for reference. "
             "Both HNE rows play the same genomes (equal training frames: the factored "
             "forward's other last bits changed no action here); DNE's nets play other "
             "episodes and another number of frames. Raw figures: "
             "docs/results/atari-system-hne.json.")
    write_section("atari-system-hne", "Frostbite HNE through the whole system (`hne up`)",
                  body, command=results.get("command"), commit=results.get("commit"))


def report(results: dict) -> None:
    baseline, generations = results["baseline"], results["generations"]
    cores = results.get("cores", os.cpu_count() or 1)
    rows = []
    fast = {r["workers"]: r for r in results.get("bf16", [])}
    for old, new in zip(results["old"], results["new"], strict=True):
        w = old["workers"]
        measured = [(f"`{baseline}`", old), ("this commit", new)]
        if w in fast:
            measured.append(("this commit, bf16 workers", fast[w]))
        for name, r in measured:
            rows.append([name, w, r["backend"], r["numerics"], f"{r['frames']:,}",
                         f"{r['wall_s']:.0f}", f"{r['fps']:,.0f}", f"{r['fps'] / w:,.0f}",
                         f"{r['fps'] / cores:,.0f}", ""])
        plural = "s" if w > 1 else ""
        for label, r in (("new", new), ("bf16", fast.get(w))):
            if r is not None:
                ratio = r["fps"] / old["fps"]
                rows.append([f"{label} ÷ old, {w} worker{plural}", w, "", "", "", "", "",
                             f"**{ratio:.2f}×**", "", "yes" if ratio >= GOAL else "no"])
    body = table(["code", "workers", "env backend", "numerics", "training frames", "wall s",
                  "frames/s", "frames/s per worker", f"frames/s per core ({cores} cores)",
                  f"goal ≥ {GOAL}×"], rows)
    body += (f"\n\nThe same run through `hne up` (embedded Redis, SQLite): Frostbite, sticky "
             f"actions, N = 64 in 2 chunks of 32, 16 eval slots, episodes capped at 4,000 "
             f"frames, {generations} generation{'s' if generations != 1 else ''}, C and E by "
             f"each version's rule. Such et al.'s "
             f"CPU Deep GA: ≈ {UBER_PER_CORE} frames/s per core (1B frames in ~1 h on 720 "
             "cores). Raw figures: docs/results/atari-system.json.")
    if fast:
        body += (" The bf16 rows: the same run with `numerics: bf16`, on `hne up --workers 0 "
                 "--bf16-workers W` (AMX); its policies now and then pick another action than "
                 "fp32's, so it plays other episodes and another number of frames.")
    write_section("atari-system", "Frostbite through the whole system (`hne up`)", body,
                  command=results.get("command"), commit=results.get("commit"))


if __name__ == "__main__":
    main()
