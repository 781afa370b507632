"""The paper's comparison, with statistics: DNE vs HNE vs random search at equal frame budgets,
run through the real system (`hne up`: API, embedded Redis, queue workers).

For each environment: every method's runs (one group per method, seeds 0..k-1), the curves and
the final-score tests from the API's compare endpoint (what the dashboard's compare page shows),
frames to a threshold, genome sizes, per-generation CSVs and a PNG of the compare page's chart,
all written under docs/ (docs/RESULTS.md, docs/results/).

The system's data lives in ``--dir`` (default ./study-data): a rerun finds the runs it already
finished there and only waits for (or submits) the rest.

Usage: python bench/study.py [classic|frostbite|frostbite-sticky|all|SLUG] [--workers 2]
       [--dir study-data]    (SLUG: one study alone, e.g. lunarlander-v3)
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import argparse
import csv
import math
import statistics
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from harness.system import chromium, running_system
from worker.evolution.config import DEFAULT_HYPER_FORM, LEGACY_HYPER
from worker.evolution.presets import get_preset

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results"
# HNE-relu is H as every HNE run before hyper.form existed (relu, the paper's sizes); HNE is
# today's default form (worker/evolution/config.py), sized for the policy.
METHODS = {"DNE": {"algorithm": "ga", "encoding": "direct"},
           "HNE-relu": {"algorithm": "ga", "encoding": "hyper", "hyper": LEGACY_HYPER},
           f"HNE-{DEFAULT_HYPER_FORM}": {"algorithm": "ga", "encoding": "hyper"},
           "RS": {"algorithm": "rs", "encoding": "direct"}}
CURVE_FIELDS = ["index", "frames_total", "frames_evaluation", "elite_validation_mean",
                "elite_validation_std", "fitness_max", "fitness_mean", "fitness_median"]


@dataclass
class Study:
    """One environment's comparison: the shared config, the budget and what counts as solved."""

    name: str
    config: dict
    seeds: int
    threshold: float
    note: str = ""
    references: list[str] = field(default_factory=list)
    twin: str | None = None  # a study run the same way but for one setting, to compare with
    twin_note: str = ""  # said when some method's curves are the same in both

    @property
    def slug(self) -> str:
        return self.name.lower().replace(" ", "-").replace("(", "").replace(")", "")

    @property
    def budget(self) -> int:
        return self.config["max_frames"]


def _classic(env: str, population: int, sigma: float, budget: int, **extra) -> dict:
    return {"env": {"id": env}, "population_size": population, "truncation": 10,
            "sigma": sigma, "elite_candidates": 5, "validation_episodes": 10,
            "test_episodes": 100, "max_generations": 100_000, "max_frames": budget,
            "chunk_size": 32, **extra}


def _frostbite(sticky: bool, budget: int) -> dict:
    """The paper's Frostbite settings (Table 1: sigma, T, trials, the Nature-DQN, Such et al.'s
    20k-frame episodes), with a population this machine can afford at this budget."""
    config = get_preset("frostbite-paper-dne").config.model_dump(mode="json")
    config.pop("algorithm"), config.pop("encoding")
    config["env"]["sticky_actions"] = sticky
    config.update({"population_size": 12, "truncation": 3, "elite_candidates": 2,
                   "validation_episodes": 1, "test_episodes": 3, "max_frames": budget,
                   "chunk_size": 6, "validation_chunk_size": 1, "eval_slots": 6})
    return config


FROSTBITE_NOTE = (
    "What this budget can and cannot show. It is enough to run the paper's network, "
    "preprocessing and methods end to end through the real system, and to see how "
    "DNE-initialised and HNE-generated networks score against a random agent at the start of "
    "evolution. It is five thousand times less than the billion frames of the published runs, "
    "so it cannot show the learning they report. Differences between methods here are "
    "differences between a few initial genomes, whatever the tests say.")
FROSTBITE_REFERENCES = [
    "a random agent scores about 65 (the standard Atari tables)",
    "Such et al.'s Deep GA reaches about 4.5k–4.8k only after 1B frames",
    "the paper (../shared/seed/) came close to the DNE paper's peak after ~365M frames over three "
    "days on 3–8 machines; its HNE runs with the z bug plateaued near random search, and a fixed "
    "run was still in progress at the time of writing"]

STUDIES = {
    "classic": [
        Study("CartPole-v1", _classic("CartPole-v1", 64, 0.05, 300_000), 5, 475.0,
              "CartPole is solved by random 4-64-64-2 tanh MLPs often enough that every method "
              "finds a 500-step policy within a generation or two."),
        Study("Acrobot-v1", _classic("Acrobot-v1", 64, 0.05, 1_000_000), 5, -100.0),
        Study("LunarLander-v3", _classic("LunarLander-v3", 128, 0.02, 1_000_000, truncation=20),
              5, 200.0, "200 is the score gymnasium calls solved."),
    ],
    "frostbite": [
        Study("Frostbite (deterministic)", _frostbite(False, 200_000), 3, 1000.0,
              FROSTBITE_NOTE, FROSTBITE_REFERENCES),
    ],
    "frostbite-sticky": [
        Study("Frostbite (sticky actions)", _frostbite(True, 200_000), 3, 1000.0,
              FROSTBITE_NOTE, FROSTBITE_REFERENCES, twin="Frostbite (deterministic)",
              twin_note="A policy that presses the same button whatever the screen plays the "
                        "same with and without sticky actions: see 'What the initial policies "
                        "do with their inputs'."),
    ],
}


def group_name(study: Study, method: str) -> str:
    return f"{study.name} {method}"


def submit(system, study: Study) -> dict[str, list[int]]:
    """The runs of each method (submitting those that the data directory does not hold)."""
    runs: dict[str, list[int]] = {}
    for method, overrides in METHODS.items():
        group = group_name(study, method)
        existing = system.api.get("/runs", params={"group": group, "limit": 500}).json()["items"]
        usable = sorted((r for r in existing if r["status"] in ("queued", "running", "completed")),
                        key=lambda r: r["seed"])
        if len(usable) < study.seeds:
            created = system.create_run(name=group, group=group, repeats=study.seeds,
                                        config={**study.config, **overrides, "seed": 0},
                                        tags=["study"])
            runs[method] = created["siblings"]
        else:
            runs[method] = [r["id"] for r in usable[: study.seeds]]
    return runs


def frames_to(curve: list[dict], threshold: float) -> int | None:
    for g in curve:
        if g["elite_validation_mean"] >= threshold:
            return g["frames_total"]
    return None


def _fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:,.{digits}f}"


ALPHA = 0.05


def reading(welch_pairs: list[dict], sizes: dict[str, tuple[int, int]]) -> str:
    """The section's findings in words, from its own numbers (so a rerun rewrites them)."""
    sentences = []
    for pair in welch_pairs:
        a, b = pair["a"].rsplit(" ", 1)[1], pair["b"].rsplit(" ", 1)[1]
        p = pair["p_value"]
        if p is None:
            sentences.append(f"{a} and {b} cannot be told apart ({pair['note']}).")
        elif p < ALPHA:
            hi, lo = (a, b) if pair["mean_a"] > pair["mean_b"] else (b, a)
            sentences.append(f"{hi} scores higher than {lo} (Welch p = {p:.3g}, "
                             f"Cohen's d = {abs(pair['effect_size']):.2f}).")
        else:
            sentences.append(f"No significant difference between {a} and {b} at {ALPHA} "
                             f"(Welch p = {p:.3g}).")
    for method in (m for m in sizes if m.startswith("HNE")):
        genome, policy = sizes[method]
        sentences.append(
            f"{method}'s genome ({genome:,} parameters) is {genome / policy:.1f}× the policy "
            f"it generates ({policy:,}): on a policy this small it compresses nothing."
            if genome > policy else f"{method}'s genome ({genome:,} parameters) is "
            f"{policy / genome:.1f}× smaller than the policy it generates ({policy:,}).")
    return " ".join(sentences)


SAME_CURVE = ["seed", "index", "frames_total", "elite_validation_mean", "fitness_max",
              "fitness_mean", "fitness_median"]


def against_twin(study: Study) -> str:
    """Which methods' curves are the same, generation for generation, in the twin study (from
    both CSVs; empty when the twin has not been run)."""
    if study.twin is None:
        return ""
    twin = next(s for part in STUDIES.values() for s in part if s.name == study.twin)
    paths = [OUT / f"{s.slug}-generations.csv" for s in (study, twin)]
    if not all(p.exists() for p in paths):
        return ""
    curves = []
    for path in paths:
        with path.open() as handle:
            rows = list(csv.DictReader(handle))
        curves.append({m: [[r[f] for f in SAME_CURVE] for r in rows if r["method"] == m]
                       for m in METHODS})
    same = [m for m in METHODS if curves[0][m] == curves[1][m]]
    differ = [m for m in METHODS if m not in same]
    words = []
    if same:
        words.append(f"{' and '.join(same)}: the same curves as in {twin.name}, generation "
                     "for generation (frames, elite and population scores of every seed)")
    if differ:
        words.append(f"{' and '.join(differ)}: different curves")
    why = f" {study.twin_note}" if same and study.twin_note else ""
    return f"Against {twin.name}: " + "; ".join(words) + "." + why


def cost(study: Study, curves: dict[int, tuple[dict, list[dict]]], workers: int) -> str:
    """What the part cost on this machine, from its runs' own clocks and frame counts."""
    runs = [run for run, _ in curves.values()]
    start = min(datetime.fromisoformat(r["started_at"]) for r in runs)
    end = max(datetime.fromisoformat(r["finished_at"]) for r in runs)
    wall = (end - start).total_seconds()
    frames = sum(r["frames_total"] for r in runs)
    per_individual = study.config["population_size"] * study.config.get(
        "episodes_per_individual", 1)
    lengths = [sum(g["frames_evaluation"] for g in curve) / (len(curve) * per_individual)
               for _, curve in curves.values() if curve]
    minutes = round(wall / 60)
    return (f"What it cost here: the {len(runs)} runs took {minutes} "
            f"minute{'' if minutes == 1 else 's'} from the "
            f"first start to the last finish (final test episodes included), "
            f"{frames / wall / workers:,.0f} training frames/s per worker. A training episode "
            f"lasted {min(lengths):,.0f}–{max(lengths):,.0f} frames on average (the range is "
            "over runs).")


def report(system, browser, study: Study, runs: dict[str, list[int]], workers: int) -> None:
    slug = study.slug
    groups = [group_name(study, m) for m in METHODS]
    welch = system.api.post("/compare", json={"groups": groups}).json()
    mann = system.api.post("/compare", json={"groups": groups, "test": "mannwhitney"}).json()
    OUT.mkdir(parents=True, exist_ok=True)
    rows, curves = [], {}
    with (OUT / f"{slug}-generations.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["method", "run_id", "seed", *CURVE_FIELDS])
        for method, ids in runs.items():
            for run_id in ids:
                run = system.api.get(f"/runs/{run_id}").json()
                curve = system.api.get(f"/runs/{run_id}/generations",
                                       params={"fields": ",".join(CURVE_FIELDS)}).json()["items"]
                curves[run_id] = (run, curve)
                for g in curve:
                    writer.writerow([method, run_id, run["seed"], *(g[f] for f in CURVE_FIELDS)])
    for method, ids in runs.items():
        name = group_name(study, method)
        final = welch["final_scores"]["groups"][name] if welch.get("final_scores") else None
        reached = [frames_to(curves[i][1], study.threshold) for i in ids]
        hit = [f for f in reached if f is not None]
        first = curves[ids[0]][0]
        rows.append([
            method, len(ids),
            f"{_fmt(final['mean'])} [{_fmt(final['ci_low'])}, {_fmt(final['ci_high'])}]"
            if final else "–",
            _fmt(final["std"]) if final else "–",
            f"{len(hit)}/{len(ids)}",
            _fmt(statistics.median(hit), 0) if hit else "–",
            f"{statistics.mean(curves[i][0]['frames_total'] for i in ids):,.0f}",
            f"{statistics.mean(curves[i][0]['generations_done'] for i in ids):.1f}",
            f"{first['genome_size']:,} / {first['policy_params']:,}",
        ])
    pairs = []
    for w, m in zip(welch["final_scores"]["pairs"], mann["final_scores"]["pairs"], strict=True):
        pairs.append([f"{w['a'].rsplit(' ', 1)[1]} vs {w['b'].rsplit(' ', 1)[1]}",
                      _fmt(w["mean_a"]), _fmt(w["mean_b"]),
                      f"{w['p_value']:.3g}" if w["p_value"] is not None else "–",
                      _fmt(w["effect_size"], 2),
                      f"{m['p_value']:.3g}" if m["p_value"] is not None else "–",
                      _fmt(m["effect_size"], 2), w["note"] or ""])
    page = browser.open("#/compare?groups=" + ",".join(groups))
    page.wait_for_selector("#compare-tables table, #no-curves", timeout=60_000)
    if welch["curves"] is not None:
        page.wait_for_function("() => document.getElementById('compare-chart')?.data?.length")
        page.locator("#compare-chart").screenshot(path=str(OUT / f"{slug}.png"))
        figure = (f"![{study.name}: mean and 95% CI of the elite score against frames]"
                  f"(results/{slug}.png)")
    else:
        figure = f"No common curve: {welch['curves_note']} (too few generations per run)."
    c = study.config
    body = (f"Through `hne up` with {workers} queue workers (one torch thread each), all runs "
            "of a part submitted together and interleaved on the queue. "
            f"Budget: **{study.budget:,} training frames per run** (validation included; the "
            f"final test episodes are not counted), {study.seeds} seeds per method, "
            f"N = {c['population_size']}, T = {c.get('truncation')}, sigma = {c['sigma']}, "
            f"C = {c['elite_candidates']}, E = {c['validation_episodes']}; final score = the "
            f"final elite's mean over {c['test_episodes']} test episodes.\n\n"
            + table(["method", "runs", "final score, mean [95% CI]", "std",
                     f"reached {study.threshold:g}", "median frames to reach it",
                     "frames used", "generations", "genome / policy parameters"], rows)
            + "\n\n" + table(["pair", "mean a", "mean b", "Welch p", "Cohen's d",
                              "Mann-Whitney p", "rank-biserial", "note"], pairs)
            + f"\n\n{figure}\n\nPer-generation data: "
              f"[results/{slug}-generations.csv](results/{slug}-generations.csv). "
              f"p-values are not corrected for the {len(pairs)} comparisons.")
    sizes = {m: (curves[ids[0]][0]["genome_size"], curves[ids[0]][0]["policy_params"])
             for m, ids in runs.items()}
    body += "\n\n**Reading.** " + reading(welch["final_scores"]["pairs"], sizes)
    body += "\n\n" + cost(study, curves, workers)
    twin = against_twin(study)
    if twin:
        body += " " + twin
    if study.note:
        body += f"\n\n{study.note}"
    if study.references:
        body += "\n\nPublished references: " + "; ".join(study.references) + "."
    write_section(slug, study.name, body, doc=RESULTS, header=RESULTS_HEADER)


# Each part, and each study alone (by its slug): a study's sections are written one by one.
PARTS = {**STUDIES, **{s.slug: [s] for part in STUDIES.values() for s in part}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=[*PARTS, "all"], nargs="?", default="classic",
                        help="a part, one study by its slug (e.g. lunarlander-v3), or all")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dir", type=Path, default=ROOT / "study-data")
    args = parser.parse_args()
    studies = [s for part in STUDIES.values() for s in part] if args.part == "all" \
        else PARTS[args.part]
    args.dir.mkdir(parents=True, exist_ok=True)
    with running_system(args.dir, workers=args.workers) as system:
        submitted = [(study, submit(system, study)) for study in studies]
        with chromium(system.base) as browser:
            for study, runs in submitted:
                start = time.monotonic()
                for ids in runs.values():
                    for run_id in ids:
                        done = system.wait_finished(run_id, timeout=6 * 3600)
                        assert done["status"] == "completed", (run_id, done["error"])
                print(f"{study.name}: finished ({time.monotonic() - start:.0f} s of waiting)")
                report(system, browser, study, runs, args.workers)


if __name__ == "__main__":
    main()
