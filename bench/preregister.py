"""The preregistered HNE parity study (issue #30): its plan, fixed before any of its runs, and
its primary analysis.

``python bench/preregister.py`` writes the plan into docs/RESULTS.md (section
``hne-parity-plan``); it is committed before ``bench/study.py hne-parity`` submits a run, so
the git history shows that the arms, seeds, margin and analysis were not chosen from the
results. The sizing by power reads only the earlier LunarLander-v3 study's per-seed scores
(docs/results/lunarlander-v3-finals.csv), none of this study's.

Why a margin in points: a margin as a percentage of a mean moves with the data it is tested on
and shrinks to nothing near zero; 20% of 135.9 (DNE's mean final test score in the earlier
study) is fixed here as ±27.2 points.
"""

from __future__ import annotations

import csv
import math
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from backend.comparison import holm
from backend.power import ALPHA, POWER, equivalence_power, equivalence_seeds

from _markdown import RESULTS, RESULTS_HEADER, table, write_section

ROOT = Path(__file__).resolve().parents[1]
EARLIER = ROOT / "docs" / "results" / "lunarlander-v3-finals.csv"
EARLIER_DNE_MEAN = 135.9  # the earlier study's DNE mean final test score (issue #30)
MARGIN = round(0.2 * EARLIER_DNE_MEAN, 1)  # ±27.2 points
FIRST_SEED = 5  # seeds 0-4 were the earlier study's, read when this one was designed
SEED_CAP = 25
SMALL_SEEDS = 5  # the secondary parts' seeds per arm (the Frostbite part: 3)
PRIMARY = ("DNE", "HNE-policy")  # the primary contrast: an equivalence test (TOST)
FAMILY = [("DNE", "HNE-policy"), ("DNE", "HNE-absolute")]  # Holm over these two
# The compression curve: HNE-policy at explicit sizings, z_dim = H's width = d, chunks of 64,
# biases generated (direct biases alone are 132 of the 4,996 parameters, more than 1/16).
COMPRESSION = (16, 8, 4, 2)


def earlier_scores() -> dict[str, list[float]]:
    """The earlier study's final test score of each seed, per method."""
    scores: dict[str, list[float]] = {}
    with EARLIER.open() as handle:
        for row in csv.DictReader(handle):
            # The final test (a column of its own since runs are scored by tests at the budget).
            final = row["final_test"] if "final_test" in row else row["test_score"]
            scores.setdefault(row["method"], []).append(float(final))
    return scores


def sizing() -> dict[str, float | int | None]:
    """Seeds per arm for 80% power to declare equivalence if the true difference is 0, from
    the earlier runs' spread (the pooled SD of DNE's and HNE-linear's final test scores: HNE's
    spread is the one the new rule may change, so DNE's alone would be optimistic)."""
    scores = earlier_scores()
    dne, hne = scores["DNE"], scores["HNE-linear"]
    pooled = math.sqrt((statistics.variance(dne) + statistics.variance(hne)) / 2)
    dne_sd = statistics.stdev(dne)
    needed = equivalence_seeds(pooled, MARGIN)
    seeds = min(needed or SEED_CAP, SEED_CAP)
    return {"pooled_sd": pooled, "dne_sd": dne_sd, "hne_sd": statistics.stdev(hne),
            "needed": needed, "needed_dne_sd": equivalence_seeds(dne_sd, MARGIN),
            "seeds": seeds, "power": equivalence_power(seeds, pooled, MARGIN),
            "power_dne_sd": equivalence_power(seeds, dne_sd, MARGIN)}


SEEDS = int(sizing()["seeds"])


def plan_text() -> str:
    s = sizing()
    seeds = f"{FIRST_SEED}–{FIRST_SEED + SEEDS - 1}"
    small = f"{FIRST_SEED}–{FIRST_SEED + SMALL_SEEDS - 1}"
    arms = table(["arm", "config", "what it tests"], [
        ["DNE", "Deep GA, direct encoding", "the reference"],
        ["HNE-absolute", "Deep GA, HNE linear (auto sizing), `hyper.mutation_scale: absolute`",
         "today's σ rule: one σ on H and z alike"],
        ["HNE-policy", "Deep GA, HNE linear (auto sizing), `hyper.mutation_scale: policy`",
         "the new rule: each target's σ moves the policy as far as a DNE mutation of σ"]])
    return f"""Written by `python bench/preregister.py` and committed before any run of this
study was submitted (`bench/study.py hne-parity`); nothing below was changed after its runs
began. The results are the sections that follow, written by `bench/study.py` from the stored
runs, whatever they show.

**Question.** Does HNE, mutated in the policy's terms (`hyper.mutation_scale: policy`,
worker/evolution/mutation_scale.py), score as well as DNE at equal frames on LunarLander-v3?

**Part 1, primary (LunarLander-v3, 1M frames).** The earlier study's settings (N = 128,
T = 20, σ = 0.02, C = 5, E = 10, 100 test episodes, the 8-64-64-4 tanh MLP), three arms:

{arms}

- Seeds: **{seeds}** per arm ({SEEDS} seeds; 0–4 were the earlier study's, which were read
  when this one was designed, and no seed of this study was used for any tuning).
- Score: each run's final elite's mean over its 100 test episodes, at the compare endpoint's
  equal-frames rule (backend/scoring.py; if some run forces validation scores, that is said).
- **Primary contrast: DNE vs HNE-policy, TOST (two one-sided Welch tests) within ±{MARGIN}
  points** (20% of {EARLIER_DNE_MEAN}, DNE's mean final test score in the earlier study, fixed
  here in points). Secondary: DNE vs HNE-absolute, the same TOST. Holm over these two
  contrasts; equivalence is declared when the Holm-adjusted TOST p < {ALPHA}. Also reported:
  Welch's test and 95% interval of each difference (how far apart, if not at parity), and the
  three pairs of the compare page with its Holm over all three.
- Sizing by power: the seeds per arm that give {POWER:.0%} power to declare equivalence when
  the true difference is 0, at the spread of the earlier runs (the pooled SD of DNE's and
  HNE-linear's final test scores, {s['pooled_sd']:.1f}: DNE {s['dne_sd']:.1f}, HNE-linear
  {s['hne_sd']:.1f}), capped at {SEED_CAP}. It needs **{s['needed']}** per arm, so the cap
  holds: at {SEEDS} seeds the primary TOST has **{s['power']:.0%} power** at that spread
  ({s['power_dne_sd']:.0%} if HNE-policy's runs vary as little as DNE's did,
  {s['dne_sd']:.1f}, which needs {s['needed_dne_sd']}). Power from the shifted central-t
  approximation (backend/comparison.py `equivalence_power`).

**Part 2, compression curve (LunarLander-v3, 1M frames, secondary).** HNE-policy at explicit
sizings z_dim = H's hidden width = d for d = {", ".join(map(str, COMPRESSION))}, chunks of 64
weights, biases generated (the policy's 132 biases alone are more than 1/16 of its 4,996
parameters, so direct biases cannot reach the smallest sizes): genome ÷ policy ≈ 1/1.9,
1/3.9, 1/7.6, 1/14.0 (the smallest this family reaches near 1/16). Seeds {small}, the final
score (as in part 1) against compression, DNE's part-1 mean as the reference line.

**Part 3 (BipedalWalker-v3, 1M frames, secondary).** DNE vs HNE-policy, seeds {small}, the
box2d study's settings (N = 64, T = 10, σ = 0.02, the 24-256-256-4 MLP), the same TOST with a
margin of 20% of DNE's mean there, labelled exploratory (no earlier run fixes it in points).

**Part 4 (Frostbite, sticky actions, 2M frames, secondary).** GA-DNE vs GA-HNE-policy, the
3 seeds of the existing 2M study (0–2, its settings), resumable across sessions
(`--state`); descriptive: 3 seeds test nothing at this spread.

**Order.** Part 1, then 2, 3 and 4, each resumable from its stored state (`--state`); part
1 in waves of 5 seeds of all three arms, so that a stopped part has whole seeds of every arm.

**What would change the conclusion.** Part 1 alone decides "at parity" or "not": equivalent
if the primary contrast's adjusted TOST p < {ALPHA}; a difference if Welch's p (Holm over the
same two contrasts) < {ALPHA}; otherwise inconclusive, with the interval of the difference and
the power it had. Parts 2–4 are reported as they come out and decide nothing."""


def primary(pairs: list[dict], group: callable) -> str:
    """The plan's primary analysis from the compare endpoint's pairs (raw p values): TOST and
    Welch of each contrast in ``FAMILY``, Holm over the family, the primary's verdict."""
    by_pair = {(p["a"], p["b"]): p for p in pairs}
    found = []
    for a, b in FAMILY:
        pair = by_pair.get((group(a), group(b)))
        if pair is None:
            return "The primary analysis waits for both arms of every contrast to finish."
        found.append(pair)
    tost = holm([(p["equivalence"] or {}).get("p_value") for p in found])
    welch = holm([p["p_value"] for p in found])
    rows, words = [], []
    for (a, b), pair, t, w in zip(FAMILY, found, tost, welch, strict=True):
        equivalent = t is not None and t < ALPHA
        differ = w is not None and w < ALPHA
        verdict = ("equivalent" if equivalent and not differ else "differ, within the margin"
                   if equivalent else "differ" if differ else "inconclusive")
        rows.append([f"{a} vs {b}" + (" (primary)" if (a, b) == PRIMARY else ""),
                     f"{pair['difference']:,.1f}",
                     f"[{pair['diff_ci_low']:,.1f}, {pair['diff_ci_high']:,.1f}]",
                     _p((pair["equivalence"] or {}).get("p_value")), _p(t),
                     _p(pair["p_value"]), _p(w), verdict])
        words.append((a, b, verdict, pair))
    a, b, verdict, pair = words[0]
    finished = min(min(p["n_a"], p["n_b"]) for p in found)
    if finished < SEEDS:
        return (f"**Interim, not the preregistered analysis**: {finished} of the plan's {SEEDS} "
                "seeds per arm have finished; the plan's analysis is run on all of them "
                "(nothing is concluded before):\n\n"
                + table(["contrast", "mean difference", "95% CI (Welch)", "TOST p",
                         "TOST p (Holm)", "Welch p", "Welch p (Holm)", "verdict so far"], rows))
    outcome = {
        "equivalent": f"**{b} is at parity with {a}**: their difference lies within ±{MARGIN}",
        "inconclusive": f"**Parity is neither shown nor refused**: the 95% interval of "
                        f"{a} − {b} runs from {pair['diff_ci_low']:,.1f} to "
                        f"{pair['diff_ci_high']:,.1f}, wider than the margin ±{MARGIN}",
    }.get(verdict, f"**{b} is not at parity with {a}**: {a} − {b} = "
                   f"{pair['difference']:,.1f} [{pair['diff_ci_low']:,.1f}, "
                   f"{pair['diff_ci_high']:,.1f}]")
    return ("**The preregistered analysis** (the plan above: TOST within ±"
            f"{MARGIN} points, Holm over the two contrasts with DNE):\n\n"
            + table(["contrast", "mean difference", "95% CI (Welch)", "TOST p", "TOST p (Holm)",
                     "Welch p", "Welch p (Holm)", "verdict"], rows)
            + f"\n\n{outcome} (n = {pair['n_a']} and {pair['n_b']}).")


def _p(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


def main() -> None:
    write_section("hne-parity-plan", "Preregistration: is HNE, mutated in the policy's terms, "
                  "at parity with DNE?", plan_text(), doc=RESULTS, header=RESULTS_HEADER)
    print(f"wrote the plan ({SEEDS} seeds per arm, margin ±{MARGIN}) into {RESULTS}")


if __name__ == "__main__":
    main()
