"""The first use of sweeps (issue #34): LunarLander-v3 HNE over the mutation power of H and of z
and the embedding's length, 3 × 3 × 3 points × 3 seeds, through the real system (`hne up`,
the sweep API) and reported from the stored sweep, whatever it shows.

``python bench/sweep_study.py plan`` writes the plan (the points, the budget, the primary
contrast and its test) into docs/RESULTS.md before any run; ``run`` makes the sweep (or finds
it in ``--dir``) and waits at most ``--minutes``, then writes the results section: every
point's n, mean and t-interval, each field's marginal means, the three main effects (Welch,
Holm over the three, the primary named in advance), the best point with the winner's curse,
the sweep page's parallel-coordinates figure and a per-run CSV. ``report`` rewrites the
section from a stopped study's ``--dir`` without training; ``save`` writes the dir's database
to docs/results/sweep-lunarlander-hne-state.db.xz (unxz it into DIR/data/hne.db to report
from it again).

Why these values: the GA's sigma is 0.02 (the LunarLander studies'); for this H (one hidden
layer of 16, chunks of 64, biases generated) the policy-matched rule derives σ_H ≈ 0.03 and
σ_z ≈ 0.165 (the median over 5 lineages at each z_dim, worker/evolution/mutation_scale.py), so
each σ is swept at about a third, one and three times that. z_dim is swept over 4, 8, 16 (the
genome: 1,484, 1,864 and 2,624 of the policy's 4,996 parameters).

Usage: python bench/sweep_study.py plan|run|report|save [--workers 2] [--dir sweep-data]
       [--minutes M] [--made-by COMMAND --made-at COMMIT --test-workers N (report)]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import argparse
import csv
import itertools
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.comparison import compare_final_scores, holm
from harness.system import chromium, running_system

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results"
SLUG = "sweep-lunarlander-hne"
NAME = "LunarLander-v3 HNE sweep (issue 34)"
BUDGET = 400_000  # training frames per run: what two hours of these two cores afford
SEEDS = 3
FIELDS = {"hyper.sigma_h": [0.01, 0.03, 0.1], "hyper.sigma_z": [0.05, 0.16, 0.5],
          "hyper.z_dim": [4, 8, 16]}
PRIMARY = "hyper.sigma_z"  # its highest level against its lowest, over every other point
BASE = {"env": {"id": "LunarLander-v3"}, "algorithm": "ga", "encoding": "hyper",
        "population_size": 128, "truncation": 20, "sigma": 0.02, "elite_candidates": 5,
        "validation_episodes": 10, "test_episodes": 100, "max_generations": 100_000,
        "chunk_size": 32, "seed": 0,
        "hyper": {"mutation_scale": "policy", "sizing": "explicit", "hidden_sizes": [16],
                  "chunk_size": 64, "generate_biases": True}}
PLAN_SECTION, RESULT_SECTION = f"{SLUG}-plan", SLUG


def request() -> dict:
    return {"name": NAME, "config": BASE, "seeds": SEEDS, "max_frames": BUDGET,
            "parallel": 4, "fields": [{"field": f, "values": v} for f, v in FIELDS.items()]}


def plan_text() -> str:
    points = len(list(itertools.product(*FIELDS.values())))
    return "\n".join([
        "Fixed before the sweep was made (`bench/sweep_study.py run` submits exactly this).",
        "",
        f"- **Points**: the grid of {', '.join(f'`{f}` ∈ {v}' for f, v in FIELDS.items())}: "
        f"{points} points × {SEEDS} seeds (0, 1, 2) = {points * SEEDS} runs, one group each.",
        "- **Base**: the Deep GA on LunarLander-v3 as in the earlier LunarLander studies (N = "
        "128, T = 20, σ = 0.02, C = 5, E = 10, 100 test episodes), HNE with H of one hidden "
        "layer of 16, chunks of 64, biases generated; σ_H and σ_z used as given.",
        f"- **Budget**: {BUDGET:,} training frames per run, about "
        f"{points * SEEDS * BUDGET / 1e6:.0f}M in all; at most 4 runs at once on 2 workers.",
        "- **Score**: as the sweep page and compare score a group (the final test mean, or the "
        "elite's validation mean at one frame budget when a run ran past it).",
        f"- **Primary contrast**: `{PRIMARY}`'s highest level against its lowest, pooled over "
        "every other field's points (27 runs a side), Welch's test. Secondary: the same "
        "contrast for the other two fields. The three p-values are Holm-adjusted as one "
        "family; the primary is read first. The runs of the two sides share seeds (the same "
        "generation 0 at equal z_dim), which Welch's test ignores: it errs on the cautious "
        "side for a positive correlation.",
        "- **Descriptive**: every point's mean and 95% t-interval (3 runs: wide), each field's "
        "marginal means, and the best point, which is the highest of 27 means and so biased "
        "upwards: it names a point to confirm on fresh seeds, it confirms nothing.",
    ])


def _mean(values: list[float]) -> float:
    return sum(values) / len(values)


def _fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None else f"{value:,.{digits}f}"


def _main_effects(sweep: dict) -> tuple[list[list[object]], str]:
    rows, found = [], []
    for field, values in FIELDS.items():
        low, high = ([r["score"] for p in sweep["points"] if p["values"][field] == v
                      for r in p["runs"] if r["score"] is not None]
                     for v in (values[0], values[-1]))
        if len(low) < 2 or len(high) < 2:
            rows.append([field, f"{values[-1]} vs {values[0]}", len(high), len(low), "–", "–",
                         "–", "–"])
            found.append(None)
            continue
        test = compare_final_scores(high, low)
        found.append(test)
        rows.append([f"**{field}** (primary)" if field == PRIMARY else field,
                     f"{values[-1]} vs {values[0]}", len(high), len(low),
                     _fmt(test["difference"]),
                     f"[{_fmt(test['diff_ci_low'])}, {_fmt(test['diff_ci_high'])}]",
                     f"{test['p_value']:.3g}", ""])
    adjusted = holm([t["p_value"] if t else None for t in found])
    for row, p in zip(rows, adjusted, strict=True):
        row[7] = "–" if p is None else f"{p:.3g}"
    primary = found[list(FIELDS).index(PRIMARY)]
    p = adjusted[list(FIELDS).index(PRIMARY)]
    if primary is None:
        verdict = "The primary contrast has too few scored runs to test."
    else:
        verdict = (f"Primary: σ_z = {FIELDS[PRIMARY][-1]} against {FIELDS[PRIMARY][0]} differs "
                   f"by {_fmt(primary['difference'])} points (95% Welch interval "
                   f"[{_fmt(primary['diff_ci_low'])}, {_fmt(primary['diff_ci_high'])}]), "
                   f"Holm-adjusted p = {p:.3g}: "
                   + ("a difference at α = 0.05." if p < 0.05 else
                      "no difference shown at α = 0.05 (which is not parity)."))
    return rows, verdict


def report(system, browser, sweep_id: int, waited_min: float, finished: bool,
           made_by: str | None = None, made_at: str | None = None) -> None:
    """The results section; ``made_by`` / ``made_at``: the command and commit that played
    the sweep, when ``report`` draws it again from its stored runs (default: this process's)."""
    sweep = system.api.get(f"/sweeps/{sweep_id}").json()
    while sweep["scoring"]["pending"]:  # each GET asks for the tests its scores wait on
        print(f"{len(sweep['scoring']['pending'])} tests at the budget pending", flush=True)
        time.sleep(10)
        sweep = system.api.get(f"/sweeps/{sweep_id}").json()
    OUT.mkdir(parents=True, exist_ok=True)
    with (OUT / f"{SLUG}-runs.csv").open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["point", *FIELDS, "run", "seed", "status", "frames", "score"])
        for p in sweep["points"]:
            for r in p["runs"]:
                out.writerow([p["index"], *(p["values"][f] for f in FIELDS), r["id"], r["seed"],
                              r["status"], r["frames_total"], r["score"]])
    page = browser.open(f"#/sweeps/{sweep_id}")
    page.wait_for_function("() => document.getElementById('sweep-parcoords')?.data?.length")
    page.locator("#sweep-parcoords").screenshot(path=str(OUT / f"{SLUG}-parcoords.png"))
    points = [[p["index"], *(p["values"][f] for f in FIELDS), f"{p['n']} / {len(p['runs'])}",
               _fmt(p["mean"]), f"[{_fmt(p['ci_low'])}, {_fmt(p['ci_high'])}]"]
              for p in sweep["points"]]
    marginal = []
    for field, values in FIELDS.items():
        for v in values:
            scores = [r["score"] for p in sweep["points"] if p["values"][field] == v
                      for r in p["runs"] if r["score"] is not None]
            marginal.append([field, v, len(scores), _fmt(_mean(scores)) if scores else "–"])
    effects, verdict = _main_effects(sweep)
    best = sweep["best"]
    best_text = "No point has two scored runs yet." if best is None else (
        f"Best point: #{best['index']} "
        + " ".join(f"{k}={v}" for k, v in sweep["points"][best["index"]]["values"].items())
        + f", mean {_fmt(best['mean'])} [{_fmt(best['ci_low'])}, {_fmt(best['ci_high'])}]: "
        + best["note"])
    status = ("finished" if finished else f"**stopped after {waited_min:.0f} minutes of "
              f"waiting**, before every run had ended (runs: {sweep['runs']})")
    body = "\n\n".join([
        f"Sweep {sweep_id} through `hne up` with 2 queue workers, {status}; the plan is the "
        "section above. Each run is scored "
        + (f"by a test of its elite at its last generation within "
           f"{sweep['scoring']['at_frames']:,} frames ({sweep['scoring']['test_episodes']} "
           "episodes on seeds that none of the episodes that chose the elite used)"
           if sweep["scoring"]["score"] else "once completed")
        + (f" ({sweep['scoring']['note']})" if sweep["scoring"]["note"] else "") + ".",
        verdict,
        table(["field", "levels", "runs (high)", "runs (low)", "difference, high − low",
               "95% Welch interval", "p", "p (Holm, 3)"], effects),
        best_text,
        f"![{NAME}: parallel coordinates of every point](results/{SLUG}-parcoords.png)",
        "**Marginal means** (every scored run at that level):\n\n"
        + table(["field", "value", "runs", "mean score"], marginal),
        "**Every point** (per-run scores: "
        f"[results/{SLUG}-runs.csv](results/{SLUG}-runs.csv)):\n\n"
        + table(["point", *FIELDS, "scored", "mean", "95% t-interval"], points),
    ])
    write_section(RESULT_SECTION, NAME, body, doc=RESULTS, header=RESULTS_HEADER,
                  command=made_by, commit=made_at)


def save(database: Path) -> None:
    """The sweep's database, compacted and xz-compressed, beside its results."""
    import lzma
    import shutil
    import sqlite3
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        compact = Path(tmp) / "state.db"
        connection = sqlite3.connect(database)
        connection.execute("VACUUM INTO ?", (str(compact),))
        connection.close()
        with compact.open("rb") as source, lzma.open(OUT / f"{SLUG}-state.db.xz", "wb") as out:
            shutil.copyfileobj(source, out)
    print(f"wrote {OUT / f'{SLUG}-state.db.xz'}")


def _existing(system) -> int | None:
    for sweep in system.api.get("/sweeps").json()["items"]:
        if sweep["name"] == NAME:
            return sweep["id"]
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("action", choices=("plan", "run", "report", "save"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dir", type=Path, default=Path("sweep-data"))
    parser.add_argument("--minutes", type=float, default=120.0)
    parser.add_argument("--test-workers", type=int, default=0,
                        help="report: queue workers that play the tests at the budget the "
                             "section waits on (default: the API plays them; refused while a "
                             "stored run is unfinished, which a worker would train on)")
    parser.add_argument("--made-by", help="report: the command that played the sweep")
    parser.add_argument("--made-at", help="report: the commit it was played at")
    args = parser.parse_args()
    if args.action == "plan":
        write_section(PLAN_SECTION, f"{NAME}: the plan", plan_text(), doc=RESULTS,
                      header=RESULTS_HEADER, machine=False)
        return
    if args.action == "save":
        save(args.dir / "data" / "hne.db")
        return
    args.dir.mkdir(parents=True, exist_ok=True)
    report_only = args.action == "report" and not args.test_workers
    if args.action == "report" and args.test_workers:
        from study import _refuse_unfinished

        _refuse_unfinished(args.dir / "data" / "hne.db")
    workers = args.test_workers if args.action == "report" else args.workers
    with running_system(args.dir, workers=max(1, workers), serve_only=report_only) as system:
        sweep_id = _existing(system)
        if sweep_id is None and args.action == "run":
            made = system.api.post("/sweeps", json=request())
            assert made.status_code == 201, made.text
            sweep_id = made.json()["id"]
            print(f"sweep {sweep_id}: {made.json()['estimate']}")
        if sweep_id is None:
            raise SystemExit(f"no sweep named {NAME!r} in {args.dir}")
        start, finished = time.monotonic(), False
        while args.action == "run" and time.monotonic() - start < args.minutes * 60:
            state = system.api.get(f"/sweeps/{sweep_id}").json()
            print(f"{(time.monotonic() - start) / 60:.0f} min: {state['runs']}", flush=True)
            if state["status"] == "completed":
                break
            time.sleep(30)
        state = system.api.get(f"/sweeps/{sweep_id}").json()
        finished = state["status"] == "completed"
        with chromium(system.base) as browser:
            report(system, browser, sweep_id, (time.monotonic() - start) / 60, finished,
                   args.made_by, args.made_at)


if __name__ == "__main__":
    main()
