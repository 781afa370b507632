"""The paper's comparison, with statistics: DNE vs HNE vs random search at equal frame budgets,
run through the real system (`hne up`: API, embedded Redis, queue workers).

For each environment: every method's runs (one group per method, seeds 0..k-1), the curves and
the final-score tests from the API's compare endpoint (what the dashboard's compare page shows),
frames to a threshold, genome sizes, per-generation CSVs and a PNG of the compare page's chart,
all written under docs/ (docs/RESULTS.md, docs/results/).

The system's data lives in ``--dir`` (default ./study-data): a rerun finds the runs it already
finished there and only waits for (or submits) the rest, and an interrupted run goes on from
its stored state. ``--minutes`` stops waiting after that long and writes the sections as far as
the runs got; ``--state FILE`` saves the database when the study stops and restores it into a
new ``--dir``, so that a study longer than one machine's lease goes on elsewhere. A study's
waves (methods x seeds) run one after another, so a stopped study has whole runs to report.

Longer than most modules because it is the whole study: its definitions, the waiting, the
resumable state and clock, and the report built from the API's numbers.

Usage: python bench/study.py [classic|box2d|frostbite|frostbite-sticky|frostbite-2m|minatar|
       minatar-10m|mujoco|humanoid|all|SLUG]
       [--workers 2] [--dir study-data] [--minutes M] [--state FILE.db.xz]
       [--report [--test-workers N]]
       (SLUG: one study alone, e.g. lunarlander-v3)
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import argparse
import csv
import json
import lzma
import math
import os
import signal
import sqlite3
import statistics
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import env_plans
import preregister

from harness.system import chromium, running_system
from worker.evolution.config import DEFAULT_HYPER_FORM, LEGACY_HYPER
from worker.evolution.genome import named_digests
from worker.evolution.presets import get_preset
from worker.evolution.registry import ALGORITHMS

import _minatar_10m as minatar_10m
import _mujoco_plan as mujoco_plan
from _atari_refs import FROSTBITE, FROSTBITE_WORDS, Reference, draw
from _markdown import RESULTS, RESULTS_HEADER, table, write_section

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results"
# HNE-relu is H as every HNE run before hyper.form existed (relu, the paper's sizes); HNE is
# today's default form (worker/evolution/config/hyper.py), sized for the policy.
# These studies ran before hyper.mutation_scale existed: their HNE arms keep its 'absolute'
# (one sigma on H and z), so that a rerun reproduces them; the preregistered parity study
# (bench/preregister.py) compares it with the new default, 'policy'.
ABSOLUTE = {"mutation_scale": "absolute"}
METHODS = {"DNE": {"algorithm": "ga", "encoding": "direct"},
           "HNE-relu": {"algorithm": "ga", "encoding": "hyper", "hyper": LEGACY_HYPER},
           f"HNE-{DEFAULT_HYPER_FORM}": {"algorithm": "ga", "encoding": "hyper",
                                         "hyper": ABSOLUTE},
           "RS": {"algorithm": "rs", "encoding": "direct"}}
# OpenAI-ES (worker/evolution/openai_es.py) over either encoding, with the study's es settings.
ES_METHODS = {"ES-DNE": {"algorithm": "es", "encoding": "direct"},
              "ES-HNE": {"algorithm": "es", "encoding": "hyper", "hyper": ABSOLUTE}}
# The preregistered parity study's arms (bench/preregister.py: fixed before its runs).
PARITY_METHODS = {"DNE": METHODS["DNE"],
                  "HNE-absolute": {"algorithm": "ga", "encoding": "hyper", "hyper": ABSOLUTE},
                  "HNE-policy": {"algorithm": "ga", "encoding": "hyper",
                                 "hyper": {"mutation_scale": "policy"}}}
COMPRESSION_METHODS = {
    f"HNE-d{d}": {"algorithm": "ga", "encoding": "hyper", "hyper": {
        "mutation_scale": "policy", "sizing": "explicit", "z_dim": d, "hidden_sizes": [d],
        "chunk_size": 64, "generate_biases": True}} for d in preregister.COMPRESSION}
CURVE_FIELDS = ["index", "frames_total", "frames_evaluation", "elite_validation_mean",
                "elite_validation_std", "fitness_max", "fitness_mean", "fitness_median"]


@dataclass
class Study:
    """One environment's comparison: the shared config, the budget and what counts as solved."""

    name: str
    config: dict
    seeds: int
    threshold: float | None  # None: no score counts as solved (MinAtar), no frames-to columns
    note: str = ""
    references: list[str] = field(default_factory=list)
    twin: str | None = None  # a study run the same way but for one setting, to compare with
    twin_note: str = ""  # said when some method's curves are the same in both
    methods: dict[str, dict] = field(default_factory=lambda: dict(METHODS))
    es: dict | None = None  # the ES methods' settings (config.es)
    also: float | None = None  # a second, lower threshold to report frames to (LunarLander: 100)
    # (methods, seeds) submitted together, wave after wave: a stopped study has finished its
    # first waves' runs, not a fraction of every run. None: one wave of every method and seed.
    waves: list[tuple[list[str], list[int]]] | None = None
    robustness: bool = False  # a table of each final elite's test episodes (mean and median)
    # The equivalence margin of every pair: this percent of |mean| of the study's first method
    # (DNE, GA-DNE). Set when the statistics were (#29), after earlier runs of these studies had
    # been read: a margin chosen before any run is the preregistered study's (#30).
    margin_percent: float | None = 10.0  # None: no equivalence test (the compression curve)
    # A margin in points, fixed before any run (the preregistered study's): used instead.
    margin_points: float | None = None
    preregistered: bool = False  # its plan is the section 'hne-parity-plan'
    first_seed: int = 0  # seeds first_seed .. first_seed + seeds - 1
    # Its first wave waits for the part's studies before it (a plan's order, game after game)
    # instead of going in with theirs.
    in_turn: bool = False
    # A paragraph more, from the system and the compare endpoint's final scores (the
    # preregistered primary analysis, the compression curve).
    after: Callable[[Any, Study, dict], str] | None = None
    published: list[Reference] = field(default_factory=list)  # drawn on the chart
    published_log: bool = True  # a log y axis for them (Frostbite's); else the chart's own
    published_points: str = "Atari 100k (400k frames)"  # the markers' legend entry
    published_words: str = ("The dotted levels and the diamonds (at 400k frames, the Atari "
                            "100k benchmark) are the published points below; the y axis is "
                            "logarithmic so that they fit beside the curves.")

    @property
    def method_waves(self) -> list[tuple[list[str], list[int]]]:
        return self.waves or [(list(self.methods),
                               list(range(self.first_seed, self.first_seed + self.seeds)))]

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

def _frostbite_2m(budget: int) -> dict:
    """Frostbite with sticky actions at a budget of millions of frames, not the paper's billion.

    Table 1 (N = 1,000, T = 10) is for 1B frames: at 2M, one generation of it would be the whole
    budget. Learning needs generations, so N = 32 (16 mirrored pairs for ES) and T = 8 (the top
    quarter). Episodes are capped at 10k frames, half of Such et al.'s 20k: in the pilot's first
    generation the episodes that reach 20k were policies that stand still until the
    temperature runs out (scores 0-110, 60% of the frames), while the scoring ones had ended by
    6k; the cap buys ~9 generations a run instead of ~6. The paper's sigma (0.005) and Nature
    DQN; up to 30 no-op starts and sticky actions (Machado et al.) in every episode; C = 2,
    E = 2. One job a generation, 16 slots (two lanes of 8: a lane pays for a block of 8
    convolutions, worker/evolution/policies.py, so full lanes are the cheap ones), validation
    one job. The final test: 30 episodes on fresh seeds (the robustness test of Ecoffet et
    al.) in two jobs of 15."""
    config = get_preset("frostbite-paper-dne").config.model_dump(mode="json")
    config.pop("algorithm"), config.pop("encoding")
    config["env"].update({"sticky_actions": True, "max_episode_frames": 10_000})
    config.update({"population_size": 32, "truncation": 8, "elite_candidates": 2,
                   "validation_episodes": 2, "test_episodes": 30, "test_chunk_episodes": 15,
                   "max_frames": budget, "chunk_size": 32, "validation_chunk_size": 2,
                   "eval_slots": 16})
    return config


FROSTBITE_2M_METHODS = {"GA-DNE": METHODS["DNE"], "GA-HNE": METHODS[f"HNE-{DEFAULT_HYPER_FORM}"],
                        "RS": METHODS["RS"], **ES_METHODS}
FROSTBITE_2M_NOTE = (
    "Settings, the same for every method: N = 32 and T = 8 (Table 1's N = 1,000 is for 1B "
    "frames: at 2M one of its generations would be the whole budget), the paper's sigma "
    "0.005, ES with Uber's Atari noise 0.02 and Adam 0.01 (not tuned here), E = 2, C = 2, "
    "episodes capped at 10k frames (half of Such et al.'s 20k: in a pilot generation the "
    "episodes that ran to 20k were policies standing still until the temperature ran out, "
    "60% of the frames, while the scoring ones had ended by 6k), up to 30 no-op starts and "
    "sticky actions in training and test alike. Only "
    "sticky actions (the harder, standard setting): deterministic runs would have doubled a "
    "study that already fills the time. The Deep GA, random search and the encodings are "
    "run first, one seed at a time (the next seed's runs start when a worker would idle), ES "
    "after, so that a stopped study has finished whole runs of the paper's comparison. What "
    "this budget still cannot show: 2M frames are 0.2% of the published runs' billion and "
    "about a dozen generations of 32, so whether HNE matches DNE when both have learned (the "
    "paper's question at 1B frames), and whether ES with N = 32 in 1.69M (or 266k) "
    "dimensions can learn at all, stay open; so does any comparison with the Atari "
    "100k agents beyond where the curves stand, since those learn from gradients at 400k "
    "frames. An earlier version of this section reported 15 runs, ES's included, from a "
    "database that was not kept: docs/results/frostbite-2m-state.db.xz held 9 of them (5 "
    "finished), and the section is now written from those alone (`--report`), so that every "
    "number in it can be recomputed from the committed state.")

STUDIES = {
    "classic": [
        Study("CartPole-v1", _classic("CartPole-v1", 64, 0.05, 300_000), 5, 475.0,
              "CartPole is solved by random 4-64-64-2 tanh MLPs often enough that every method "
              "finds a 500-step policy within a generation or two."),
        Study("Acrobot-v1", _classic("Acrobot-v1", 64, 0.05, 1_000_000), 5, -100.0),
        Study("LunarLander-v3", _classic("LunarLander-v3", 128, 0.02, 1_000_000, truncation=20),
              5, 200.0, "200 is the score gymnasium calls solved. ES's noise and step size "
              "(0.05, 0.05) were picked, in process at this budget, from trials of "
              "(0.05, 0.02) and (0.1, 0.03) on seed 0 and (0.05, 0.05) on seeds 0-2 (finals "
              "-48, 157; 183, 249, -92): those seeds are also three of the study's five, "
              "which favours ES; nothing else was tuned, and the GA's settings are the "
              "earlier sections'.",
              methods={**METHODS, **ES_METHODS}, es={"sigma": 0.05, "learning_rate": 0.05},
              also=100.0),
    ],
    "box2d": [
        Study("BipedalWalker-v3", _classic("BipedalWalker-v3", 64, 0.02, 300_000,
                                           policy={"hidden_sizes": [256, 256]}),
              5, 300.0, "300 is the score gymnasium calls solved; episodes are capped at "
              "1,000 frames (the CLI's box2d default). The budget is 300,000 frames per run, "
              "not the 1,000,000 of the other box2d figures: at 1M the 25 runs would have "
              "taken ~80 minutes on these two cores (5% of their frames were played in the "
              "first 4.5 minutes). The policy has two hidden layers of 256 "
              "(73,220 weights) so that the hypernetwork compresses it (HNE's genome: 14,372). "
              "ES's settings (noise 0.02, Adam 0.01, the bipedalwalker-es preset's) were not "
              "tuned on this env. What this budget can and cannot show: 300,000 frames are a "
              "handful of generations of 64 walkers, enough to run the five methods and this "
              "policy end to end through the real system, not enough to learn to walk; the "
              "differences here are between initial populations and a few updates, whatever "
              "the tests say.",
              methods={k: v for k, v in {**METHODS, **ES_METHODS}.items() if k != "HNE-relu"},
              es={"sigma": 0.02, "learning_rate": 0.01}, also=0.0),
    ],
    "frostbite": [
        Study("Frostbite (deterministic)", _frostbite(False, 200_000), 3, 1000.0,
              FROSTBITE_NOTE, FROSTBITE_REFERENCES),
    ],
    "frostbite-2m": [
        Study("Frostbite at 2M frames (sticky actions)", _frostbite_2m(2_000_000), 3, 1000.0,
              FROSTBITE_2M_NOTE, FROSTBITE_WORDS, methods=FROSTBITE_2M_METHODS,
              es={"sigma": 0.02, "learning_rate": 0.01}, also=300.0,
              waves=[(methods, [seed]) for methods in (["GA-DNE", "GA-HNE", "RS"],
                                                       ["ES-DNE", "ES-HNE"])
                     for seed in range(3)], robustness=True,
              published=FROSTBITE),
    ],
    "frostbite-sticky": [
        Study("Frostbite (sticky actions)", _frostbite(True, 200_000), 3, 1000.0,
              FROSTBITE_NOTE, FROSTBITE_REFERENCES, twin="Frostbite (deterministic)",
              twin_note="A policy that presses the same button whatever the screen plays the "
                        "same with and without sticky actions: see 'What the initial policies "
                        "do with their inputs'."),
    ],
    "hne-parity": [],  # filled below: its hooks need the functions that follow
}


def group_name(study: Study, method: str) -> str:
    return f"{study.name} {method}"


def method_config(study: Study, method: str, seed: int) -> dict:
    """The config a run of ``method`` is submitted with: the study's, the method's, the seed
    (and the study's ES settings for an ES method)."""
    overrides = study.methods[method]
    if overrides["algorithm"] == "es":
        overrides = {**overrides, "es": study.es or {}}
    return {**study.config, **overrides, "seed": seed}


def submit(system, study: Study, wave: tuple[list[str], list[int]],
           runs: dict[str, list[int]]) -> list[int]:
    """The runs of a wave, submitting those the data directory does not hold; ``runs`` (each
    method's run ids, in seed order) gains them. Returns the wave's run ids."""
    methods, seeds = wave
    ids = []
    for method in methods:
        group = group_name(study, method)
        existing = system.api.get("/runs", params={"group": group, "limit": 500}).json()["items"]
        usable: dict[int, int] = {}
        for r in sorted(existing, key=lambda r: r["id"]):
            if r["status"] in ("queued", "running", "completed"):
                usable.setdefault(r["seed"], r["id"])
        for seed in seeds:
            if seed not in usable:
                usable[seed] = system.create_run(
                    name=group, group=group, config=method_config(study, method, seed),
                    tags=["study"])["id"]
            ids.append(usable[seed])
        known = runs.setdefault(method, [])
        known.extend(usable[seed] for seed in seeds if usable[seed] not in known)
    return ids


def stored_runs(system, study: Study) -> dict[str, list[int]]:
    """Every stored run of the study's methods that is or may still be going (one per seed,
    the first, in seed order), submitting nothing: what a ``--report`` invocation reads."""
    runs: dict[str, list[int]] = {}
    for method in study.methods:
        items = system.api.get("/runs", params={"group": group_name(study, method),
                                                "limit": 500}).json()["items"]
        first: dict[int, int] = {}
        for r in sorted(items, key=lambda r: r["id"]):
            if r["status"] in ("queued", "running", "completed"):
                first.setdefault(r["seed"], r["id"])
        if first:
            runs[method] = [first[seed] for seed in sorted(first)]
    return runs


def frames_to(curve: list[dict], threshold: float, budget: float = math.inf) -> int | None:
    """The frames after which the elite's validation mean first reached ``threshold``, within
    ``budget`` frames; None if it never did."""
    for g in curve:
        if g["frames_total"] > budget:
            return None
        if g["elite_validation_mean"] >= threshold:
            return g["frames_total"]
    return None


def _fmt(value: float | None, digits: int = 1) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) \
        else f"{value:,.{digits}f}"


def _sig(value: float | None) -> str:
    """Two significant digits, none after the point from 10 up: a detectable effect of 0.4
    must not print as 0."""
    if value is None or math.isnan(value) or value == 0:
        return _fmt(value, 0)
    return _fmt(value, max(0, 1 - math.floor(math.log10(abs(value)))))


def _short(name: str) -> str:
    return name.rsplit(" ", 1)[1]


def reading(pairs: list[dict], sizes: dict[str, tuple[int, int]], margin: float | None,
            preregistered: bool = False) -> str:
    """The section's findings in words, from the compare endpoint's Holm-adjusted tests and
    equivalence verdicts (backend/comparison.verdict), so a rerun rewrites them."""
    sentences, open_pairs = [], []
    within = f"±{margin:,.1f}" if margin is not None else ""
    for pair in pairs:
        a, b, p = _short(pair["a"]), _short(pair["b"]), pair["p_adjusted"]
        tost = (pair["equivalence"] or {}).get("p_adjusted")
        verdict = pair["verdict"]
        if verdict in ("a>b", "a<b"):
            hi, lo = (a, b) if verdict == "a>b" else (b, a)
            sentences.append(f"{hi} scores higher than {lo} (Welch p = {p:.3g} after Holm, "
                             f"Cohen's d = {abs(pair['effect_size']):.2f}).")
        elif verdict == "equivalent":
            sentences.append(f"{a} and {b} are equivalent within {within} (TOST p = "
                             f"{tost:.3g} after Holm; " + (
                                 "the preregistered margin)." if preregistered else
                                 "an exploratory margin, set after earlier runs were read)."))
        elif verdict == "both":
            sentences.append(f"{a} and {b} differ (Welch p = {p:.3g} after Holm) by less than "
                             f"{within} (TOST p = {tost:.3g}).")
        elif pair["p_value"] is None:
            sentences.append(f"{a} and {b} cannot be told apart ({pair['note']}).")
        else:
            detect = pair["detectable_effect"]
            open_pairs.append(f"{a} vs {b} (p = {p:.3g}"
                              + (f", TOST p = {tost:.3g}" if tost is not None else "")
                              + (f"; n = {pair['n_a']} and {pair['n_b']} detect about "
                                 f"{_sig(detect)}" if detect is not None else "") + ")")
    if open_pairs:
        sentences.append(
            "Neither a difference nor "
            + (f"equivalence within {within}" if margin is not None else "equivalence (no "
               "margin)") + " is shown for " + "; ".join(open_pairs) + " (p after Holm; "
            "\"detect\": the difference these seeds find with 80% power).")
    for method in (m for m in sizes if "HNE" in m):
        genome, policy = sizes[method]
        sentences.append(
            f"{method}'s genome ({genome:,} parameters) is {genome / policy:.1f}× the policy "
            f"it generates ({policy:,}): on a policy this small it compresses nothing."
            if genome > policy else f"{method}'s genome ({genome:,} parameters) is "
            f"{policy / genome:.1f}× smaller than the policy it generates ({policy:,}).")
    return " ".join(sentences)


def _p(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


WORDS = {"a>b": "a > b", "a<b": "a < b", "equivalent": "equivalent", "both": "differ, within "
         "the margin", "inconclusive": "inconclusive"}
STATISTICS_WORDS = (
    "Intervals are Student's t-intervals of the mean (a difference: Welch's), valid at these "
    "few seeds. p (Holm): adjusted over the {pairs} pairs shown; the verdicts and the Reading "
    "use the adjusted values at α = 0.05. {tost} \"Inconclusive\" means neither a "
    "difference nor equivalence is shown. Detectable: the difference a two-sided t-test finds "
    "with 80% power at these n (pooled SD × d).")
TOST_WORDS = (
    "TOST: two one-sided Welch tests of a difference within ±{margin} ({percent}% of "
    "{reference}'s mean); \"equivalent\" needs TOST p (Holm) < 0.05. The margin was set "
    "after earlier runs of these studies had been read, so an equivalence here is exploratory, "
    "not a preregistered finding.")


def tost_words(study: Study, reference: str, margin: float) -> str:
    if study.margin_points is not None:
        return (f"TOST: two one-sided Welch tests of a difference within ±{_fmt(margin)} "
                "points, the margin the preregistration fixed before these runs; "
                "\"equivalent\" needs TOST p (Holm) < 0.05.")
    return TOST_WORDS.format(percent=f"{study.margin_percent:g}", reference=_short(reference),
                             margin=_fmt(margin))


TEST_WAIT_S = 6 * 3600  # a study's tests at the budget are played by its workers meanwhile


def compared(system, request: dict, study: Study | None = None) -> dict:
    """The compare endpoint's answer once every run's test at the budget has landed: its
    first call asks for the tests (on the study's own number of test episodes), which the
    system's workers (or its API, with ``--report``) play; it is asked again until none is
    pending, so a section is never written on some runs' scores only."""
    if study is not None:
        request = {**request, "test_episodes": study.config["test_episodes"]}
    deadline, said = time.monotonic() + TEST_WAIT_S, None
    while True:
        answer = system.api.post("/compare", json=request).json()
        tables = ([answer["final_scores"]] if answer.get("final_scores")
                  else [e["final_scores"] for e in (answer.get("by_environment") or {}).values()])
        pending = sum(len(t["pending"]) for t in tables)
        if not pending:
            return answer
        if time.monotonic() > deadline:
            raise SystemExit(f"{pending} tests at the budget still pending after "
                             f"{TEST_WAIT_S / 3600:.0f} h: no section is written without them")
        if pending != said:
            print(f"{pending} tests at the budget pending", flush=True)
            said = pending
        time.sleep(5)


def scoring_words(scored: dict) -> str:
    """How the compare endpoint scored the runs (backend/scoring.py), in a sentence."""
    if not scored:
        return ""
    return (f"Every run is compared at {scored['at_frames']:,} frames (the fewest any run used; "
            f"a generation may end up to {scored['tolerance']:.0%} past it) by a test of its "
            f"elite at its last generation within that budget: {scored['test_episodes']} "
            "episodes on seeds that none of the training or validation episodes that chose "
            "the elite used (the elite's validation mean, biased upwards by that choice, is "
            "listed beside it and used by no verdict)."
            + (f" {scored['frames_note'][0].upper()}{scored['frames_note'][1:]}."
               if scored["frames_note"] else ""))


def write_finals(slug: str, scored: dict, methods: dict[str, str],
                 final_tests: dict[int, float | None]) -> str:
    """Every run's score as compared (per seed) into ``{slug}-finals.csv``, and as a table."""
    if not scored:
        return ""
    fields = ["run", "seed", "generation", "score", "validation", "bias", "frames",
              "final_frames", "unequal"]
    rows = []
    with (OUT / f"{slug}-finals.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["method", *fields, "final_test", "score_kind", "test_episodes",
                         "at_frames"])
        for group, runs in scored["runs"].items():
            for r in runs:
                writer.writerow([methods[group], *(r[f] for f in fields), final_tests[r["run"]],
                                 scored["score"], scored["test_episodes"], scored["at_frames"]])
                rows.append([methods[group], r["seed"], r["run"], r["generation"],
                             _fmt(r["score"]) if r["score"] is not None else r["test"],
                             _fmt(r["validation"]), _fmt(r["bias"]), f"{r['frames']:,}",
                             f"{r['final_frames']:,}", _fmt(final_tests[r["run"]]),
                             "yes" if r["unequal"] else ""])
    return table(["method", "seed", "run", "generation", "test at the budget", "validation",
                  "validation − test", "at frames", "frames used", "final test",
                  "unequal frames"], rows)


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
                       for m in study.methods})
    same = [m for m in study.methods if curves[0][m] == curves[1][m]]
    differ = [m for m in study.methods if m not in same]
    words = []
    if same:
        words.append(f"{' and '.join(same)}: the same curves as in {twin.name}, generation "
                     "for generation (frames, elite and population scores of every seed)")
    if differ:
        words.append(f"{' and '.join(differ)}: different curves")
    why = f" {study.twin_note}" if same and study.twin_note else ""
    return f"Against {twin.name}: " + "; ".join(words) + "." + why


def cost(study: Study, curves: dict[int, tuple[dict, list[dict]]], workers: int,
         clock: Clock) -> str:
    """What the part cost on this machine, from its runs' own clocks and frame counts (and the
    study's, for the time it was up between the first start and the last finish)."""
    runs = [run for run, _ in curves.values() if run["started_at"]]
    if not runs:
        return "No run has stored a generation yet."
    start = min(datetime.fromisoformat(r["started_at"]) for r in runs)
    end = max(datetime.fromisoformat(r["finished_at"] or r["updated_at"]) for r in runs)
    wall = clock.up_seconds(start, end)
    stops = clock.invocations(start, end) - 1
    frames = sum(r["frames_total"] for r in runs)
    tested = sum(r.get("frames_test") or 0 for r in runs)
    # Each run's own N: a study's arms may differ in it (MuJoCo's ES and GA).
    lengths = [sum(g["frames_evaluation"] for g in curve) / (
        len(curve) * run["config"]["population_size"]
        * run["config"].get("episodes_per_individual", 1))
        for run, curve in curves.values() if curve]
    minutes = round(wall / 60)
    cores = os.cpu_count() or 1
    played = (f" With the final tests' {tested:,} frames, {(frames + tested) / wall:,.0f} "
              f"frames/s in all: {(frames + tested) / wall / workers:,.0f} per worker, "
              f"{(frames + tested) / wall / cores:,.0f} per core ({cores} cores)."
              if tested else "")
    resumed = (f" over {stops + 1} invocations of the study (stopped and resumed {stops} "
               f"time{'' if stops == 1 else 's'}; the time it was down is not counted)"
               if stops else "")
    return (f"What it cost here: the {len(runs)} runs took {minutes} "
            f"minute{'' if minutes == 1 else 's'} from the "
            f"first start to the last finish{resumed} (final test episodes included), "
            f"{frames / wall / workers:,.0f} training frames/s per worker, "
            f"{frames / wall / cores:,.0f} per core.{played} A training episode "
            f"lasted {min(lengths):,.0f}–{max(lengths):,.0f} frames on average (the range is "
            "over runs).")


def robustness(curves: dict[int, tuple[dict, list[dict]]], runs: dict[str, list[int]],
               episodes: int) -> tuple[str, str]:
    """Each final elite on its test episodes (fresh seeds, random no-op starts, sticky
    actions: Ecoffet et al.'s re-test of the Deep GA's elites) against the score it was
    selected on, and a sentence on what the medians say."""
    rows, ratios = [], []
    for method, ids in runs.items():
        for run_id in ids:
            run, curve = curves[run_id]
            returns = run.get("test_returns")
            if not returns or not curve:
                continue
            chosen = curve[-1]["elite_validation_mean"]
            median = statistics.median(returns)
            ratios.append((method, median, chosen))
            rows.append([method, run["seed"], _fmt(chosen), _fmt(statistics.mean(returns)),
                         _fmt(median), _fmt(min(returns), 0), _fmt(max(returns), 0)])
    if not rows:
        return "", ""
    text = table(["method", "seed", "final elite's validation score",
                  f"test mean ({episodes} episodes)", "test median", "worst", "best"], rows)
    below = sum(1 for _, median, chosen in ratios if median < chosen)
    words = (f"{below} of the {len(ratios)} final elites have a test median below the "
             "validation score they were kept for (the validation episodes are few and "
             "selected on, the test's are fresh).")
    return text, words


def against_published(study: Study, finals: dict[str, dict]) -> str:
    """Where each method's mean final score stands among the published points."""
    if not study.published or not finals:
        return ""
    ladder = sorted(study.published, key=lambda r: r.score)
    words = []
    for method, final in finals.items():
        above = [r for r in ladder if r.score <= final["mean"]]
        below = [r for r in ladder if r.score > final["mean"]]
        words.append(f"{method} ({_fmt(final['mean'])}) is "
                     + (f"above {above[-1].label}" if above else "below every one")
                     + (f" and below {below[0].label}" if above and below else ""))
    return "Against the published points: " + "; ".join(words) + "."


def progress(study: Study, curves: dict[int, tuple[dict, list[dict]]],
             runs: dict[str, list[int]], minutes: float) -> str:
    """How far a stopped study got: every run that has not finished, and how to go on."""
    rows = [[method, run_id, curves[run_id][0]["seed"], curves[run_id][0]["status"],
             f"{curves[run_id][0]['frames_total']:,} of {study.budget:,}",
             curves[run_id][0]["generations_done"],
             _fmt(curves[run_id][1][-1]["elite_validation_mean"]) if curves[run_id][1] else "–"]
            for method, ids in runs.items() for run_id in ids
            if curves[run_id][0]["status"] != "completed"]
    waiting = [f"{m} seed {n}" for methods, seeds in study.method_waves for m in methods
               for n in seeds if not any(curves[i][0]["seed"] == n for i in runs.get(m, []))]
    return (f"**How far it got.** This section was written after {minutes:.0f} minutes of the "
            "study (over every invocation), before every run had finished; the statistics "
            "above are over the finished runs. Unfinished runs:\n\n"
            + table(["method", "run", "seed", "status", "frames", "generations",
                     "last elite score"], rows)
            + ("\n\nNot yet submitted: " + ", ".join(waiting) + "." if waiting else "")
            + "\n\nRunning the same command again with the same `--dir` continues these runs "
              "from their stored state and rewrites this section (`--state FILE` carries the "
              "database to another machine).")


def report(system, browser, study: Study, runs: dict[str, list[int]], workers: int,
           clock: Clock, minutes: float | None = None) -> None:
    """The study's section, from its stored runs; ``minutes`` when it stopped before the end."""
    slug = study.slug
    OUT.mkdir(parents=True, exist_ok=True)
    curves = {}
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
    # The statistics are over finished runs only (a stopped study's others are listed apart).
    done = {m: [i for i in ids if curves[i][0]["status"] == "completed"]
            for m, ids in runs.items()}
    done = {m: ids for m, ids in done.items() if ids}
    compared_ids = [i for ids in done.values() for i in ids]
    reference = group_name(study, next(iter(study.methods)))
    request = {"runs": compared_ids, "margin": study.margin_percent, "margin_unit": "percent",
               "reference": reference} if study.margin_points is None else \
        {"runs": compared_ids, "margin": study.margin_points, "margin_unit": "points"}
    if reference not in {group_name(study, m) for m in done} or (
            study.margin_points is None and study.margin_percent is None):
        request = {"runs": compared_ids}  # no reference run yet, or a part without a margin
    welch = compared(system, request, study) if done else {}
    mann = compared(system, {**request, "test": "mannwhitney"}, study) if done else {}
    scored = welch.get("final_scores") or {}
    finals = {m: scored["groups"][group_name(study, m)] for m in done} if scored else {}
    budget = scored.get("at_frames", study.budget)
    rows = []
    for method, ids in done.items():
        final = finals.get(method)
        reached = [frames_to(curves[i][1], study.threshold, budget * 1.05) for i in ids] \
            if study.threshold is not None else []
        hit = [f for f in reached if f is not None]
        lower = [frames_to(curves[i][1], study.also, budget * 1.05) for i in ids] \
            if study.also is not None else []
        lower_hit = [f for f in lower if f is not None]
        first = curves[ids[0]][0]
        rows.append([
            method, len(ids),
            f"{_fmt(final['mean'])} [{_fmt(final['ci_low'])}, {_fmt(final['ci_high'])}]"
            if final else "–",
            _fmt(final["std"]) if final else "–",
            *([f"{len(hit)}/{len(ids)}", _fmt(statistics.median(hit), 0) if hit else "–"]
              if study.threshold is not None else []),
            *([f"{len(lower_hit)}/{len(ids)}",
               _fmt(statistics.median(lower_hit), 0) if lower_hit else "–"]
              if study.also is not None else []),
            f"{statistics.mean(curves[i][0]['frames_total'] for i in ids):,.0f}",
            f"{statistics.mean(curves[i][0]['generations_done'] for i in ids):.1f}",
            f"{first['genome_size']:,} / {first['policy_params']:,}",
        ])
    welch_pairs = scored.get("pairs", [])
    mann_pairs = mann["final_scores"]["pairs"] if mann.get("final_scores") else []
    margin = scored.get("margin")
    pairs = []
    for w, m in zip(welch_pairs, mann_pairs, strict=True):
        tost = (w["equivalence"] or {}).get("p_adjusted")
        pairs.append([f"{_short(w['a'])} vs {_short(w['b'])}",
                      _fmt(w["difference"]),
                      f"[{_fmt(w['diff_ci_low'])}, {_fmt(w['diff_ci_high'])}]",
                      _p(w["p_value"]), _p(w["p_adjusted"]), _fmt(w["effect_size"], 2),
                      _p(tost), _sig(w["detectable_effect"]),
                      _p(m["p_value"]), _p(m["p_adjusted"]), WORDS[w["verdict"]],
                      w["note"] or ""])
    per_seed = write_finals(slug, scored, {group_name(study, m): m for m in done},
                            {i: curves[i][0]["test_score"] for i in compared_ids})
    figure = "No finished method to draw yet."
    if welch.get("curves") is not None:
        page = browser.open("#/compare?runs=" + ",".join(map(str, compared_ids))
                            + f"&tests={study.config['test_episodes']}")
        page.wait_for_selector("#compare-tables table, #no-curves", timeout=60_000)
        page.wait_for_function("() => document.getElementById('compare-chart')?.data?.length")
        if study.published:
            draw(page, study.published, study.published_log, study.published_points)
        page.locator("#compare-chart").screenshot(path=str(OUT / f"{slug}.png"))
        figure = (f"![{study.name}: mean and 95% CI of the elite score against frames]"
                  f"(results/{slug}.png)")
        if study.published:
            figure += "\n\n" + study.published_words
    elif welch:
        figure = f"No common curve: {welch['curves_note']} (too few generations per run)."
    c = study.config
    # C and E as the first run stored them (a study may leave them to their defaults for N).
    stored = next(iter(curves.values()))[0]["config"] if curves else c
    body = (f"Through `hne up` with {workers} queue workers (one torch thread each), all runs "
            "of a part submitted together and interleaved on the queue"
            + (" (in waves: " + "; then ".join(
                f"{', '.join(m)} seed{'s' if len(n) > 1 else ''} {', '.join(map(str, n))}"
                for m, n in study.method_waves) + ")" if len(study.method_waves) > 1 else "")
            + ". "
            f"Budget: **{study.budget:,} training frames per run** (validation included; the "
            f"final test episodes are not counted), {study.seeds} seeds per method, "
            + (arm_settings(curves, runs) if curves and (any(
                key in arm for arm in study.methods.values() for key in ARM_FIELDS)
                or all(arm.get("algorithm") == "es" for arm in study.methods.values())) else
               f"N = {c['population_size']}, T = {c.get('truncation')}, sigma = {c['sigma']}, "
               f"C = {stored['elite_candidates']}, E = {stored['validation_episodes']}"
               + (f"; ES: mirrored pairs of the same N, noise {study.es['sigma']}, Adam "
                  f"{study.es['learning_rate']}, L2 0.005, the mean validated on E episodes "
                  "each generation" if study.es and any(m.startswith("ES") for m in runs)
                  else ""))
            + f"; score = the mean of a test at the budget over {c['test_episodes']} "
              "episodes (each run's final test, on as many episodes, is listed apart). "
            + scoring_words(scored) + "\n\n"
            + table(["method", "runs", "score at the budget, mean [95% t-interval]", "std",
                     *([f"validation reached {study.threshold:g}", "median frames to reach it"]
                       if study.threshold is not None else []),
                     *([f"validation reached {study.also:g}", "median frames to reach it"]
                       if study.also is not None else []),
                     "frames used", "generations", "genome / policy parameters"], rows)
            + ("\n\n" + per_seed if per_seed else "")
            + ("\n\n" + table(["pair", "mean a − mean b", "95% CI (Welch)", "Welch p",
                                "Welch p (Holm)", "Cohen's d",
                                f"TOST p (Holm), ±{_fmt(margin)}" if margin else "TOST p",
                                "detectable at 80% power", "Mann-Whitney p",
                                "Mann-Whitney p (Holm)", "verdict", "note"], pairs)
               + "\n\n" + STATISTICS_WORDS.format(pairs=len(pairs), tost=tost_words(
                   study, reference, margin) if margin is not None else
                   ("No equivalence test: this part has no margin (its plan's)."
                    if study.margin_percent is None and study.margin_points is None else
                    f"No equivalence test: {_short(reference)}, the reference, has no "
                    "finished run."))
               if pairs else "")
            + f"\n\n{figure}\n\nPer-generation data: "
              f"[results/{slug}-generations.csv](results/{slug}-generations.csv); per-seed "
              f"final scores: [results/{slug}-finals.csv](results/{slug}-finals.csv).")
    sizes = {m: (curves[ids[0]][0]["genome_size"], curves[ids[0]][0]["policy_params"])
             for m, ids in runs.items()}
    if study.after is not None and scored:
        body += "\n\n" + study.after(system, study, scored)
    body += "\n\n**Reading.** " + reading(welch_pairs, sizes, margin, study.preregistered)
    published = against_published(study, finals)
    if published:
        body += " " + published
    if study.robustness:
        text, words = robustness(curves, done, c["test_episodes"])
        env = next(iter(curves.values()))[0]["config"]["env"]  # as stored: every default
        if text:
            body += ("\n\n**Robustness of the final elites** (each on its "
                     f"{c['test_episodes']} test episodes: fresh seeds, up to "
                     f"{env['noop_max']} random no-op starts, sticky actions "
                     f"{'on' if env['sticky_actions'] else 'off'}):\n\n{text}\n\n{words}")
    body += "\n\n" + cost(study, curves, workers, clock)
    twin = against_twin(study)
    if twin:
        body += " " + twin
    if minutes is not None:
        body += "\n\n" + progress(study, curves, runs, minutes)
    if study.note:
        body += f"\n\n{study.note}"
    if study.references:
        body += "\n\nPublished references: " + "; ".join(study.references) + "."
    write_section(slug, study.name, body, doc=RESULTS, header=RESULTS_HEADER)


# Settings an arm may set for itself (the MuJoCo plan's ES and GA differ in them).
ARM_FIELDS = ("population_size", "truncation", "sigma", "elite_candidates")


def arm_settings(curves: dict[int, tuple[dict, list[dict]]], runs: dict[str, list[int]]) -> str:
    """Each method's N, T, sigma, C and E (or ES's noise and Adam) as its first stored run has
    them, for a study whose arms set their own."""
    phrases = []
    for method, ids in runs.items():
        config = curves[ids[0]][0]["config"]
        words = [f"N = {config['population_size']}"]
        if config["algorithm"] == "es":
            es = config["es"]
            words += [f"mirrored pairs, noise {es['sigma']}, Adam {es['learning_rate']}, L2 "
                      f"{es['weight_decay']}, the mean validated on E = "
                      f"{config['validation_episodes']} episodes each generation"]
        else:
            unused = ALGORITHMS[config["algorithm"]].unused
            words += [f"{name} = {config[key]}" for name, key in (("T", "truncation"),
                                                                  ("sigma", "sigma"))
                      if key not in unused]
            words += [f"C = {config['elite_candidates']}",
                      f"E = {config['validation_episodes']}"]
        phrases.append(f"{method}: {', '.join(words)}")
    return "; ".join(phrases)


def run_waves(system, study: Study, runs: dict[str, list[int]], deadline: float,
              workers: int) -> bool:
    """Submit the waves of ``study`` in order and wait for them all. The next wave goes in as
    soon as fewer runs than workers are unfinished, so that no worker idles while a wave's last
    run plays alone (a Frostbite generation is one job). False when the deadline came first:
    the runs stay stored, and a rerun goes on with them."""
    if time.monotonic() >= deadline:  # submit nothing more: a study in turn stays unstarted
        runs.update(stored_runs(system, study))
        return False
    waves = list(study.method_waves)
    unfinished = submit(system, study, waves.pop(0), runs)
    while unfinished or waves:
        while waves and len(unfinished) < workers:
            unfinished += submit(system, study, waves.pop(0), runs)
        if time.monotonic() >= deadline:
            return False
        still = []
        for run_id in unfinished:
            run = system.api.get(f"/runs/{run_id}").json()
            assert run["status"] not in ("failed", "cancelled"), (run_id, run["error"])
            if run["status"] != "completed":
                still.append(run_id)
        unfinished = still
        if unfinished:
            time.sleep(5)
    return True


class Clock:
    """When each invocation of the study was up, kept in its data directory (rewritten every
    half minute, so a machine restart loses at most that): a stopped and resumed study's runs
    span the gap between, and its cost counts only the time some invocation was up."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.spans = json.loads(self.path.read_text()) if self.path.exists() else []
        self.spans.append({"start": datetime.now(UTC).isoformat(), "end": None})
        self._stop = threading.Event()
        self._beat = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(30):
            self.save()

    def save(self) -> None:
        self.spans[-1]["end"] = datetime.now(UTC).isoformat()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(self.spans, indent=1) + "\n")

    def __enter__(self) -> Clock:
        self.save()
        self._beat.start()
        return self

    def __exit__(self, *_) -> None:
        self._stop.set()
        self.save()

    def total_minutes(self) -> float:
        self.spans[-1]["end"] = datetime.now(UTC).isoformat()
        return sum((datetime.fromisoformat(s["end"]) - datetime.fromisoformat(s["start"]))
                   .total_seconds() for s in self.spans) / 60

    def invocations(self, start: datetime, end: datetime) -> int:
        """How many invocations were up at some time between ``start`` and ``end``."""
        return sum(1 for s in self.spans if datetime.fromisoformat(s["start"]) < end
                   and datetime.fromisoformat(s["end"] or s["start"]) > start)

    def up_seconds(self, start: datetime, end: datetime) -> float:
        """Seconds between ``start`` and ``end`` during which an invocation was up."""
        self.spans[-1]["end"] = datetime.now(UTC).isoformat()
        total = 0.0
        for span in self.spans:
            a = max(start, datetime.fromisoformat(span["start"]))
            b = min(end, datetime.fromisoformat(span["end"]))
            total += max(0.0, (b - a).total_seconds())
        return total


def restore_state(directory: Path, state: Path) -> bool:
    """Start a data directory without a database from a saved one (``save_state``): a study
    stopped on another machine goes on where it stopped (the database is the system's source
    of truth; Redis is rebuilt from it). False when there was nothing to restore."""
    database = directory / "data" / "hne.db"
    if database.exists() or not state.exists():
        return False
    database.parent.mkdir(parents=True, exist_ok=True)
    database.write_bytes(lzma.decompress(state.read_bytes()))
    return True


def prune(database: Path) -> int:
    """Drop from a copy of a study's database what no report or replay reads: a finished ES
    run's checkpoints that none of its elites is built on (Adam's moments, and the means of
    generations whose elite was another), dense vectors of the genome's size that only a run
    going on would need. Returns how many checkpoints it dropped."""
    with sqlite3.connect(database) as db:
        dropped = 0
        finished = [r for (r,) in db.execute("SELECT id FROM runs WHERE status = 'completed'")]
        for run_id in finished:
            kept = {d for (genome,) in db.execute(
                "SELECT genome FROM elites WHERE run_id = ?", (run_id,))
                for d in named_digests(json.loads(genome))}
            stored = [d for (d,) in db.execute(
                "SELECT digest FROM checkpoints WHERE run_id = ?", (run_id,))]
            gone = [d for d in stored if d not in kept]
            db.executemany("DELETE FROM checkpoints WHERE run_id = ? AND digest = ?",
                           [(run_id, d) for d in gone])
            dropped += len(gone)
    with sqlite3.connect(database) as db:
        db.execute("VACUUM")
    return dropped


STATE_MAX_BYTES = 1 << 30  # a pruned study database past this is refused, not compressed


def save_state(directory: Path, state: Path, max_bytes: int = STATE_MAX_BYTES) -> None:
    """The data directory's database, consistent (SQLite's backup), pruned (``prune``) and
    xz-compressed. Past ``max_bytes`` once pruned it is refused with its largest runs named:
    xz at preset 9 spends minutes of a core per GB, often after a SIGTERM whose sender will
    not wait, for a state no repository should hold."""
    database = directory / "data" / "hne.db"
    copy = directory / "state-copy.db"
    with sqlite3.connect(database) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    prune(copy)
    size = copy.stat().st_size
    if size > max_bytes:
        with sqlite3.connect(copy) as db:
            largest = db.execute("SELECT run_id, SUM(size) FROM checkpoints GROUP BY run_id "
                                 "ORDER BY 2 DESC LIMIT 3").fetchall()
        copy.unlink()
        runs = ", ".join(f"run {r} {b / 1e6:,.0f} MB" for r, b in largest) or "none"
        raise SystemExit(f"study state: {size / 1e6:,.0f} MB once pruned, over the "
                         f"{max_bytes / 1e6:,.0f} MB a state may be; not saved to {state} "
                         f"(checkpoints by run: {runs}; the data directory keeps everything)")
    state.parent.mkdir(parents=True, exist_ok=True)
    state.write_bytes(lzma.compress(copy.read_bytes(), preset=9))
    copy.unlink()


def primary_analysis(system, study: Study, scored: dict) -> str:
    """The preregistered primary analysis (bench/preregister.py) of a parity study."""
    return preregister.primary(scored.get("pairs", []), lambda m: group_name(study, m))


def compression_curve(system, study: Study, scored: dict) -> str:
    """The compression study's final scores against genome ÷ policy, with part 1's DNE (its
    mean and t-interval) as the reference line and its auto-sized HNE-policy as one more
    point: a table and results/{slug}-curve.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    part1 = PARITY[0]
    reference = compared(system, {"runs": [
        i for ids in stored_runs(system, part1).values() for i in ids
        if system.api.get(f"/runs/{i}").json()["status"] == "completed"]}, part1)
    groups = (reference.get("final_scores") or {}).get("groups", {})
    points = [(m, group_name(study, m)) for m in study.methods] \
        + [("HNE-policy (auto, part 1)", group_name(part1, "HNE-policy"))]
    rows, xs = [], []
    for label, group in points:
        stats = (scored.get("groups") or {}).get(group) or groups.get(group)
        runs = system.api.get("/runs", params={"group": group, "limit": 1}).json()["items"]
        if not stats or not runs:
            continue
        ratio = runs[0]["genome_size"] / runs[0]["policy_params"]
        rows.append([label, f"1/{1 / ratio:.1f}", f"{runs[0]['genome_size']:,}", stats["n"],
                     f"{_fmt(stats['mean'])} [{_fmt(stats['ci_low'])}, {_fmt(stats['ci_high'])}]"])
        xs.append((ratio, stats, label))
    dne = groups.get(group_name(part1, "DNE"))
    if not xs:
        return "No compression run has finished yet."
    figure, axes = plt.subplots(figsize=(7, 4), dpi=110)
    for ratio, stats, label in xs:
        low, high = stats["ci_low"], stats["ci_high"]
        error = None if low is None else [[stats["mean"] - low], [high - stats["mean"]]]
        axes.errorbar([ratio], [stats["mean"]], yerr=error, fmt="o" if "auto" not in label
                      else "s", color="C1" if "auto" in label else "C0", capsize=4)
    if dne:
        axes.axhline(dne["mean"], color="C2", label=f"DNE (part 1, n = {dne['n']})")
        if dne["ci_low"] is not None:
            axes.axhspan(dne["ci_low"], dne["ci_high"], color="C2", alpha=0.15)
    axes.set_xscale("log", base=2)
    axes.set_xlabel("genome ÷ policy parameters")
    axes.set_ylabel("final score (mean, 95% t-interval)")
    axes.set_title("LunarLander-v3, 1M frames: HNE-policy against compression")
    axes.legend(loc="lower right")
    figure.tight_layout()
    figure.savefig(OUT / f"{study.slug}-curve.png")
    plt.close(figure)
    return ("**The compression curve** (squares: part 1's auto-sized HNE-policy; the line and "
            "band: part 1's DNE, mean and 95% t-interval):\n\n"
            + table(["arm", "genome ÷ policy", "genome", "runs",
                     "final score, mean [95% t-interval]"], rows)
            + f"\n\n![final score against compression](results/{study.slug}-curve.png)")


PARITY_WORDS = ("Preregistered: the arms, seeds, margin and analysis are the plan's "
                "(section 'Preregistration' above), fixed before any of these runs.")
PARITY = [
    Study("LunarLander-v3 parity (preregistered)",
          _classic("LunarLander-v3", 128, 0.02, 1_000_000, truncation=20), preregister.SEEDS,
          200.0, PARITY_WORDS, methods=PARITY_METHODS, also=100.0,
          margin_points=preregister.MARGIN, preregistered=True,
          first_seed=preregister.FIRST_SEED, after=primary_analysis,
          waves=[(list(PARITY_METHODS), list(range(first, min(first + 5, preregister.FIRST_SEED
                                                             + preregister.SEEDS))))
                 for first in range(preregister.FIRST_SEED,
                                    preregister.FIRST_SEED + preregister.SEEDS, 5)]),
    Study("LunarLander-v3 compression (preregistered)",
          _classic("LunarLander-v3", 128, 0.02, 1_000_000, truncation=20),
          preregister.SMALL_SEEDS, 200.0, PARITY_WORDS + " Secondary: it decides nothing.",
          methods=COMPRESSION_METHODS, also=100.0, first_seed=preregister.FIRST_SEED,
          margin_percent=None, after=compression_curve),
    Study("BipedalWalker-v3 parity (preregistered)",
          _classic("BipedalWalker-v3", 64, 0.02, 1_000_000, policy={"hidden_sizes": [256, 256]}),
          preregister.SMALL_SEEDS, 300.0, PARITY_WORDS + " Secondary; its margin (20% of DNE's "
          "mean here) is not fixed in points, so an equivalence is exploratory.",
          methods={m: PARITY_METHODS[m] for m in ("DNE", "HNE-policy")}, also=0.0,
          margin_percent=20.0, first_seed=preregister.FIRST_SEED,
          waves=[(["DNE", "HNE-policy"], [seed]) for seed in range(
              preregister.FIRST_SEED, preregister.FIRST_SEED + preregister.SMALL_SEEDS)]),
    Study("Frostbite 2M parity (preregistered)", _frostbite_2m(2_000_000), 3,
          1000.0, PARITY_WORDS + " Secondary and descriptive (3 seeds). " + FROSTBITE_2M_NOTE,
          methods={"GA-DNE": METHODS["DNE"], "GA-HNE-policy": PARITY_METHODS["HNE-policy"]},
          # The plan made this part descriptive ("3 seeds test nothing at this spread"): no
          # margin, so no equivalence verdict. The code first had the exploratory 20% here, and
          # the section read "equivalent" (TOST p 0.0117 at ±47.9); removed after the runs, as
          # for part 2, to follow the plan. Nothing about a run or a score changes.
          also=300.0, margin_percent=None,
          waves=[(["GA-DNE", "GA-HNE-policy"], [seed]) for seed in range(3)],
          robustness=True, published=FROSTBITE),
]
STUDIES["hne-parity"] = PARITY


def _minatar(game: str, budget: int = env_plans.MINATAR_BUDGET) -> dict:
    """The MinAtar plan's settings (bench/env_plans.py) over the game's GA preset; ``budget``:
    the follow-up's (bench/_minatar_10m.py), all else as planned at 2M."""
    config = get_preset(f"minatar-{game.lower()}-ga").config.model_dump(mode="json")
    config.pop("algorithm"), config.pop("encoding")
    config.update(env_plans.MINATAR_SETTINGS, max_frames=budget)
    # "C and E at their defaults for N" were (3, 5) for N = 64 when the plan was written: MinAtar
    # had no measured episode priors (length ratio 1, worker/evolution/episode_priors.py). Every
    # run of the study so far has them; pinned so that priors measured later leave its remaining
    # games' validation as planned.
    config.update(elite_candidates=3, validation_episodes=5)
    return config


def minatar_verdicts(system, games: tuple[str, ...], parts: list[Study]
                     ) -> tuple[dict, dict, dict]:
    """Each finished game's final scores ``{game: {arm: {seed: score}}}``, its primary
    verdict (GA-DNE vs RS, the compare endpoint's, Holm over the game's pairs) and that pair's
    Holm-adjusted p, from the runs stored for ``parts`` (one study per game)."""
    finals, verdicts, adjusted = {}, {}, {}
    dne, rs = env_plans.MINATAR_PRIMARY
    for game, part in zip(games, parts, strict=True):
        runs = stored_runs(system, part)
        ids = [i for ids in runs.values() for i in ids
               if system.api.get(f"/runs/{i}").json()["status"] == "completed"]
        scored = (compared(system, {"runs": ids}, part).get("final_scores")
                  or {}) if ids else {}
        if not scored:
            continue
        finals[game] = {m: {r["seed"]: r["score"] for r in scored["runs"].get(
            group_name(part, m), []) if r["score"] is not None} for m in part.methods}
        if min(len(finals[game][m]) for m in (dne, rs)) < part.seeds:
            continue
        for pair in scored["pairs"]:
            if (pair["a"], pair["b"]) == (group_name(part, dne), group_name(part, rs)):
                verdicts[game], adjusted[game] = pair["verdict"], pair["p_adjusted"]
            elif (pair["a"], pair["b"]) == (group_name(part, rs), group_name(part, dne)):
                verdicts[game] = {"a>b": "a<b", "a<b": "a>b"}.get(pair["verdict"],
                                                                    pair["verdict"])
                adjusted[game] = pair["p_adjusted"]
    return finals, verdicts, adjusted


def minatar_games(system, study: Study, scored: dict) -> str:
    """The MinAtar plan's primary contrast over games and its aggregate, from every game's
    stored runs: written as their own section, refreshed by each game's report."""
    finals, verdicts, _ = minatar_verdicts(system, env_plans.MINATAR_GAMES, STUDIES["minatar"])
    write_section("minatar-across-games", "MinAtar across games (preregistered)",
                  MINATAR_WORDS + "\n\n**The primary contrast over games.**\n\n"
                  + env_plans.minatar_primary(verdicts) + "\n\n**The aggregate.** "
                  + env_plans.minatar_aggregate(finals), doc=RESULTS, header=RESULTS_HEADER)
    return ("The plan's primary contrast over the five games, and the aggregate: section "
            "'MinAtar across games (preregistered)'.")


MINATAR_WORDS = ("Preregistered: the arms, seeds, budget, normaliser and primary contrast are "
                 "the plan's (section 'Preregistration: MinAtar, the Deep GA against random "
                 "search' above), fixed before any of these runs.")
STUDIES["minatar"] = [
    Study(f"MinAtar {game}", _minatar(game), env_plans.MINATAR_SEEDS, None, MINATAR_WORDS,
          methods=dict(env_plans.MINATAR_ARMS), margin_percent=None, preregistered=True,
          waves=[(list(env_plans.MINATAR_ARMS), [seed])
                 for seed in range(env_plans.MINATAR_SEEDS)], after=minatar_games, in_turn=True)
    for game in env_plans.MINATAR_GAMES]


def minatar_10m_games(system, study: Study, scored: dict) -> str:
    """The follow-up's primary contrast over its games (bench/_minatar_10m.py)."""
    _, verdicts, adjusted = minatar_verdicts(system, minatar_10m.GAMES, STUDIES["minatar-10m"])
    write_section(minatar_10m.SECTION, minatar_10m.TITLE, MINATAR_10M_WORDS
                  + "\n\n**The primary contrast over its games.**\n\n"
                  + minatar_10m.primary(verdicts, adjusted), doc=RESULTS,
                  header=RESULTS_HEADER)
    return f"The follow-up's primary contrast over its games: section '{minatar_10m.TITLE}'."


MINATAR_10M_WORDS = ("Preregistered: the games, arms, seeds, budget and primary contrast are "
                     f"the plan's (section '{minatar_10m.PLAN_TITLE}' above), fixed before any "
                     "of these runs.")
STUDIES["minatar-10m"] = [
    Study(f"MinAtar {game} 10M", _minatar(game, minatar_10m.BUDGET), env_plans.MINATAR_SEEDS,
          None, MINATAR_10M_WORDS, methods=dict(env_plans.MINATAR_ARMS), margin_percent=None,
          preregistered=True, waves=[(list(env_plans.MINATAR_ARMS), [seed])
                                     for seed in range(env_plans.MINATAR_SEEDS)],
          after=minatar_10m_games, in_turn=True)
    for game in minatar_10m.GAMES]



def _mujoco(env_id: str) -> dict:
    """The MuJoCo plan's settings (bench/_mujoco_plan.py) over the task's ES preset."""
    config = get_preset(f"{env_id.split('-')[0].lower()}-es").config.model_dump(mode="json")
    for key in ("algorithm", "encoding", "es", "population_size"):
        config.pop(key)
    return {**config, **mujoco_plan.MUJOCO_SETTINGS}


MUJOCO_WORDS = ("Preregistered: the arms, seeds, budget, margin and primary contrast are the "
                "plan's (section 'Preregistration: MuJoCo, ES over HNE against ES over DNE' "
                "above), fixed before any of these runs.")
STUDIES["mujoco"] = [
    Study(f"MuJoCo {env_id}", _mujoco(env_id), mujoco_plan.MUJOCO_SEEDS, None, MUJOCO_WORDS,
          methods=dict(mujoco_plan.MUJOCO_ARMS), es=dict(mujoco_plan.MUJOCO_ES),
          margin_points=mujoco_plan.margin(env_id), preregistered=True,
          waves=[(list(mujoco_plan.MUJOCO_ARMS), [seed])
                 for seed in range(mujoco_plan.MUJOCO_SEEDS)], in_turn=True,
          published=mujoco_plan.references(env_id), published_log=False,
          published_points="Salimans et al.'s ES (gym -v1)",
          published_words=mujoco_plan.REFERENCE_WORDS)
    for env_id in mujoco_plan.MUJOCO_ENVS]



# About 3 hours of both cores at Humanoid's in-process rate (docs/BENCHMARKS.md, ~1.3k steps/s
# a core): "as long as a few hours allow", and a run that finishes, so that its section has a
# final test and a curve. Salimans et al.'s runs were far longer (they report wall time only).
HUMANOID_BUDGET = 25_000_000


def _humanoid() -> dict:
    """Salimans et al.'s Humanoid settings (the humanoid-es preset), with a final test, at a
    budget a few sessions reach."""
    config = get_preset("humanoid-es").config.model_dump(mode="json")
    for key in ("algorithm", "encoding", "es"):
        config.pop(key)
    return {**config, "validation_episodes": 30, "test_episodes": 30,
            "max_frames": HUMANOID_BUDGET}


# Issue #33: "one seed for as long as a few hours allow, resumable". Salimans et al. publish no
# Humanoid curve against timesteps (their Figure 1 is wall time to a score of 6,000 against CPU
# cores; Mania et al. 2018 say they "did not specify the exact number of timesteps"), so the
# only published mark to draw is that score.
STUDIES["humanoid"] = [
    Study("Humanoid-v5 ES", _humanoid(), 1, 6000.0,
          "One seed of OpenAI-ES with Salimans et al.'s settings at 25M timesteps, resumed "
          "across sessions (`--minutes`, `--state`): descriptive, no test.",
          methods={"ES-DNE": {"algorithm": "es", "encoding": "direct"}},
          es=get_preset("humanoid-es").config.es.model_dump(mode="json"), margin_percent=None,
          published=[Reference("6,000: Salimans et al.'s target", 6000.0, None)],
          published_log=False, published_points="",
          published_words="The dotted level is the score Salimans et al. time their ES to "
          "(6,000, their Figure 1); they publish no curve against timesteps to draw instead.",
          in_turn=True)]  # `study.py all` does not start it beside every other first wave

# Each part, and each study alone (by its slug): a study's sections are written one by one.
PARTS = {**STUDIES, **{s.slug: [s] for part in STUDIES.values() for s in part}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("part", choices=[*PARTS, "all"], nargs="?", default="classic",
                        help="a part, one study by its slug (e.g. lunarlander-v3), or all")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--dir", type=Path, default=ROOT / "study-data")
    parser.add_argument("--minutes", type=float,
                        help="stop waiting after this many minutes and write the sections as "
                             "far as the runs got (a rerun goes on from there)")
    parser.add_argument("--state", type=Path,
                        help="an xz file of the study's database: restored into a --dir that "
                             "has none, written back when the study stops (to go on with a "
                             "study on another machine)")
    parser.add_argument("--report", action="store_true",
                        help="write the sections from the runs stored in --dir (or --state) "
                             "and nothing else: the API alone is started (`hne serve`), so "
                             "no run is submitted and none trains on")
    parser.add_argument("--test-workers", type=int, default=0,
                        help="with --report: start `hne up` with this many queue workers to "
                             "play the tests at the budget that the sections wait on (refused "
                             "if a stored run is unfinished: a worker would train it on)")
    parser.add_argument("--spans", type=Path,
                        help="the clock's file, when each invocation was up (default: beside "
                             "--state, else in --dir)")
    args = parser.parse_args()
    studies = [s for part in STUDIES.values() for s in part] if args.part == "all" \
        else PARTS[args.part]
    args.dir.mkdir(parents=True, exist_ok=True)
    if args.state is not None and restore_state(args.dir, args.state):
        print(f"restored the study's database from {args.state}")
    # A SIGTERM (kill, a closing terminal) unwinds like Ctrl-C, so that the system this
    # study started (`hne up`: API, Redis, workers) stops with it instead of playing on.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    deadline = time.monotonic() + (args.minutes * 60 if args.minutes is not None else 24 * 3600)
    try:
        run_studies(studies, args, deadline)
    finally:
        if args.state is not None and (args.dir / "data" / "hne.db").exists():
            save_state(args.dir, args.state)
            print(f"saved the study's database to {args.state}")


def _refuse_unfinished(database: Path) -> None:
    """A report with workers trains nothing only if no stored run is unfinished."""
    with sqlite3.connect(database) as db:
        unfinished = db.execute("SELECT id, status FROM runs WHERE status NOT IN "
                                "('completed', 'failed', 'cancelled')").fetchall()
    if unfinished:
        raise SystemExit(f"--test-workers: runs {', '.join(str(r) for r, _ in unfinished)} are "
                         "unfinished, and a worker would train them on; report without "
                         "workers (the API plays the tests), or finish the study first")


def run_studies(studies: list[Study], args: argparse.Namespace, deadline: float) -> None:
    start = time.monotonic()
    # The clock travels with a saved state (the time spent before counts in the cost).
    spans = args.spans or (args.state.with_name(args.state.name.split(".")[0] + "-spans.json")
                           if args.state is not None else args.dir / "study-spans.json")
    if args.report:
        if args.test_workers:
            _refuse_unfinished(args.dir / "data" / "hne.db")
        with Clock(spans) as clock, running_system(
                args.dir, workers=args.test_workers, serve_only=not args.test_workers
        ) as system, chromium(system.base) as browser:
            for study in studies:
                runs = stored_runs(system, study)
                if not runs:
                    continue  # not started: no section until it has runs
                unfinished = any(system.api.get(f"/runs/{i}").json()["status"] != "completed"
                                 for ids in runs.values() for i in ids)
                report(system, browser, study, runs, args.workers, clock,
                       clock.total_minutes() if unfinished else None)
        return
    with Clock(spans) as clock, running_system(args.dir, workers=args.workers) as system:
        # Every study's first wave at once (a part's studies interleave on the queue), but
        # for those that wait their turn (run_waves submits theirs).
        submitted = [(study, {}) for study in studies]
        for study, runs in submitted:
            if not study.in_turn:
                submit(system, study, study.method_waves[0], runs)
        with chromium(system.base) as browser:
            for study, runs in submitted:
                finished = run_waves(system, study, runs, deadline, args.workers)
                waited = (time.monotonic() - start) / 60
                print(f"{study.name}: {'finished' if finished else 'stopped'} "
                      f"({waited:.0f} minutes of waiting)")
                if not runs:
                    continue  # not started: no section until it has runs
                report(system, browser, study, runs, args.workers, clock,
                       None if finished else clock.total_minutes())


if __name__ == "__main__":
    main()
