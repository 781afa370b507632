"""The selection bias of the validation score, from every committed study's stored runs, and the
verdicts of the re-scored studies before and after they were scored by tests (issue 49).

A generation's elite is the best of C candidates on its E validation episodes (and those the
best of N on training episodes), so its validation mean overstates what it plays on episodes
that chose nothing: the winner's curse (Thaler 1988; in RL evaluation, Henderson et al. 2018,
"Deep reinforcement learning that matters", and Agarwal et al. 2021 on reporting final
performance). Its size depends on the arm's spread and on C, so a comparison scored by
validation compares differently biased numbers.

Two sections of docs/RESULTS.md, both from the databases in ``docs/results/*-state.db.xz``:

1. **Selection bias**: per state, environment and arm, validation − test at the same
   generation with Student's t-interval over runs (``backend.comparison.group_summary``, the
   compare page's). "final" pairs each run's final test (its ``test_episodes`` on the
   final-test seeds) with the last elite's validation mean: every committed study has them.
   "budget" pairs each test at the budget (``elite_tests``, seeds that chose nothing) with the
   validation mean of its generation's elite: the states that were re-scored have them.
2. **Before and after**: for each study whose state holds its tests at the budget, every pair
   of arms as the compare endpoint scored it before (every run by its elite's validation mean
   at its scored generation: what the printed verdict rested on) and now (the tests), with the
   study's own margin and Holm over the study's pairs.

Usage: python bench/selection_bias.py [STATE.db.xz ...]  (with PYTHONPATH=.:bench; default:
every committed state)
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import json
import lzma
import sqlite3
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import study as studies

from backend import comparison, scoring

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

ROOT = Path(__file__).resolve().parents[1]
STATES = ROOT / "docs" / "results"
BIAS_SECTION = "selection-bias"
BEFORE_AFTER_SECTION = "rescored-verdicts"


@contextmanager
def restored(state: Path) -> Iterator[sqlite3.Connection]:
    """The state's SQLite database, decompressed into a temporary file, read-only."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "state.db"
        path.write_bytes(lzma.decompress(state.read_bytes()))
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            yield db
        finally:
            db.close()


def _has_tests(db: sqlite3.Connection) -> bool:
    return bool(db.execute("SELECT 1 FROM sqlite_master WHERE name = 'elite_tests'").fetchone())


def bias_pairs(db: sqlite3.Connection) -> list[tuple[str, str, str, float, float]]:
    """(kind, environment, arm, validation, test) of every stored test: each completed run's
    final test beside its last elite's validation mean ("final"), and each test at a budget
    beside its generation's elite's ("budget")."""
    pairs = []
    rows = db.execute("""
        SELECT r.env_id, r.group_name, e.validation_mean, r.test_score FROM runs r
        JOIN elites e ON e.run_id = r.id AND e.generation = (
            SELECT MAX(generation) FROM elites WHERE run_id = r.id)
        WHERE r.status = 'completed' AND r.test_score IS NOT NULL AND r.group_name IS NOT NULL
        """)
    pairs += [("final", env, arm, v, t) for env, arm, v, t in rows]
    if _has_tests(db):
        rows = db.execute("""
            SELECT r.env_id, r.group_name, e.validation_mean, p.returns FROM elite_tests t
            JOIN runs r ON r.id = t.run_id JOIN replays p ON p.id = t.replay_id
            JOIN elites e ON e.run_id = t.run_id AND e.generation = t.generation
            WHERE p.status = 'completed' AND r.group_name IS NOT NULL
            """)
        pairs += [("budget", env, arm, v, float(np.mean(json.loads(returns))))
                  for env, arm, v, returns in rows]
    return pairs


def bias_table(states: list[Path]) -> tuple[str, list[list[object]]]:
    """The section's table and its rows (state, kind, environment, arm, n, means, bias)."""
    rows = []
    for state in states:
        with restored(state) as db:
            pairs = bias_pairs(db)
        grouped: dict[tuple[str, str, str], list[tuple[float, float]]] = {}
        for kind, env, arm, v, t in pairs:
            grouped.setdefault((kind, env, arm), []).append((v, t))
        name = state.name.removesuffix("-state.db.xz")
        for (kind, env, arm), values in sorted(grouped.items(),
                                               key=lambda item: (item[0][1], item[0][2],
                                                                 item[0][0])):
            v, t = np.array(values).T
            bias = comparison.group_summary(v - t)
            interval = ("–" if bias["ci_low"] is None
                        else f"[{bias['ci_low']:,.1f}, {bias['ci_high']:,.1f}]")
            rows.append([name, kind, env, arm, bias["n"], f"{v.mean():,.1f}", f"{t.mean():,.1f}",
                         f"{bias['mean']:+,.1f}", interval])
    return table(["state", "test", "environment", "arm", "runs", "validation mean",
                  "test mean", "validation − test", "95% CI (t)"], rows), rows


def _scores(db: sqlite3.Connection, study: studies.Study
            ) -> tuple[dict[str, list[float]], dict[str, list[float]], int, list[int], bool
                       ] | None:
    """The study's completed runs scored at its budget as the compare endpoint scored them
    before (validation, or final tests where no run went past the budget) and now (the tests
    at the budget stored in the state), by group; the budget; the runs with no test there;
    and whether "before" was validation (None: the state holds no test of this study)."""
    records: dict[str, list[scoring.RunScores]] = {}
    final_tests: dict[int, float | None] = {}
    for method in study.methods:
        group = studies.group_name(study, method)
        first: dict[int, int] = {}
        for run_id, seed, test in db.execute(
                "SELECT id, seed, test_score FROM runs WHERE group_name = ? AND "
                "status = 'completed' ORDER BY id", (group,)):
            first.setdefault(seed, run_id)
            final_tests.setdefault(run_id, test)
        for seed in sorted(first):
            curve = db.execute('SELECT "index", frames_total, elite_validation_mean FROM '
                               'generations WHERE run_id = ? ORDER BY "index"',
                               (first[seed],)).fetchall()
            g, f, v = (np.array(c) for c in zip(*curve, strict=True))
            records.setdefault(group, []).append(scoring.RunScores(first[seed], seed, g, f, v))
    if not records:
        return None
    budget = scoring.scored_generations(records)
    episodes = study.config["test_episodes"]
    every = [r for runs in records.values() for r in runs]
    # The rule before: final tests only if every run was scored at its last generation and
    # tested, else every run by its elite's validation mean at its scored generation.
    by_validation = any(budget.index[r.run] < r.frames.size - 1 or final_tests[r.run] is None
                        for r in every)
    before, after, missing = {}, {}, []
    for group, runs in records.items():
        for r in runs:
            before.setdefault(group, []).append(
                float(r.scores[budget.index[r.run]]) if by_validation
                else float(final_tests[r.run]))
            found = db.execute(
                "SELECT p.returns FROM elite_tests t JOIN replays p ON p.id = t.replay_id "
                "WHERE t.run_id = ? AND t.generation = ? AND t.episodes = ? AND "
                "p.status = 'completed'", (r.run, budget.generation[r.run], episodes)).fetchone()
            if found is None:
                missing.append(r.run)
            else:
                after.setdefault(group, []).append(float(np.mean(json.loads(found[0]))))
    if not after:
        return None
    return before, after, budget.at_frames, missing, by_validation


def _margin(study: studies.Study, scores: dict[str, list[float]]) -> float | None:
    """The study's margin in points, as its report asks the compare endpoint for it."""
    if study.margin_points is not None:
        return study.margin_points
    if study.margin_percent is None:
        return None
    reference = scores.get(studies.group_name(study, next(iter(study.methods))))
    return None if not reference else study.margin_percent / 100 * abs(float(np.mean(reference)))


def _pair_text(pair: dict, margin: float | None) -> list[str]:
    tost = (pair["equivalence"] or {}).get("p_adjusted") if margin is not None else None
    return [f"{pair['difference']:,.1f}", f"{pair['p_adjusted']:.3g}",
            "–" if tost is None else f"{tost:.3g}", studies.WORDS[pair["verdict"]]]


def before_after(states: list[Path]) -> str:
    """Every re-scored study's pairs, before (validation) and after (tests), side by side."""
    rows, notes, changes = [], [], []
    for state in states:
        with restored(state) as db:
            if not _has_tests(db):
                continue
            for part in studies.STUDIES.values():
                for study in part:
                    scored = _scores(db, study)
                    if scored is None:
                        continue
                    before, after, at_frames, missing, by_validation = scored
                    if missing:
                        notes.append(f"{study.name}: runs {', '.join(map(str, missing))} have "
                                     "no test at the budget in the state and are left out")
                    tables = {}
                    for when, scores in (("before", before), ("after", after)):
                        margin = _margin(study, scores)
                        tables[when] = (comparison.final_score_table(scores, margin=margin),
                                        margin)
                    old = {(p["a"], p["b"]): p for p in tables["before"][0]["pairs"]}
                    for pair in tables["after"][0]["pairs"]:
                        was = old.get((pair["a"], pair["b"]))
                        if was is None:
                            continue
                        prefix = f"{study.name} "
                        name = (f"{pair['a'].removeprefix(prefix)} vs "
                                f"{pair['b'].removeprefix(prefix)}")
                        changed = "**yes**" if was["verdict"] != pair["verdict"] else "no"
                        if was["verdict"] != pair["verdict"]:
                            changes.append(f"{study.name}, {name}: "
                                           f"{studies.WORDS[was['verdict']]} → "
                                           f"{studies.WORDS[pair['verdict']]}")
                        rows.append([study.name, name, f"{at_frames:,}",
                                     "validation" if by_validation else "final test",
                                     *_pair_text(was, tables["before"][1]),
                                     *_pair_text(pair, tables["after"][1]), changed])
    if not rows:
        return "No committed state holds tests at the budget yet."
    headers = ["study", "pair (a vs b)", "budget (frames)", "scored before by",
               "before: mean a − b",
               "p (Holm)", "TOST p (Holm)", "verdict", "after: mean a − b", "p (Holm)",
               "TOST p (Holm)", "verdict", "verdict changed"]
    return ("Before: as the compare endpoint scored the runs until now: by each elite's "
            "validation mean at its last generation within the budget whenever some run went "
            "past the budget (else by the final tests). After: the same runs at the same "
            "generations, scored by a test of that generation's elite on seeds that chose "
            "nothing, on the study's own number of test episodes. Same margins (a percent "
            "margin is taken of the reference arm's mean under each score), Welch, Holm over "
            "each study's pairs, α = 0.05. The preregistered analyses are as they were "
            "planned; only the number they are computed on has changed.\n\n"
            + table(headers, rows)
            + ("\n\n" + "; ".join(notes) + "." if notes else "")
            + "\n\n**Where a verdict changed** ("
            + f"{len(changes)} of {len(rows)} pairs): "
            + ("; ".join(changes) + "." if changes else "none."))


def main() -> None:
    states = [Path(a) for a in sys.argv[1:]] or sorted(STATES.glob("*-state.db.xz"))
    text, rows = bias_table(states)
    kinds = {row[1] for row in rows}
    write_section(BIAS_SECTION, "Selection bias of the validation score", (
        "Validation − test at the same generation, per arm, from every committed study's "
        "stored runs (`docs/results/*-state.db.xz`). *final*: the run's final test (on the "
        "final-test seeds) beside its last elite's validation mean; *budget*: the test at "
        "the budget that now scores the run (seeds that none of the episodes that chose the "
        "elite used) beside its generation's validation mean. A positive difference is the "
        "winner's curse of choosing the elite on its validation episodes; it differs between "
        "arms, which is why no verdict reads validation scores. Intervals: Student's t over "
        "the arm's runs (none for one run)."
        + ("" if "budget" in kinds else " No state holds tests at the budget yet.")
        + "\n\n" + text), doc=RESULTS, header=RESULTS_HEADER, machine=False)
    write_section(BEFORE_AFTER_SECTION, "Re-scored by tests at the budget: verdicts before and "
                  "after", before_after(states), doc=RESULTS, header=RESULTS_HEADER,
                  machine=False)


if __name__ == "__main__":
    main()
