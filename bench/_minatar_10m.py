"""The plan of the MinAtar follow-up at 10M steps (issue #33), fixed before its runs.

The preregistered MinAtar study (bench/env_plans.py, ``minatar-plan``) ended with the Deep GA
beating random search on 2 of 5 games at 2M agent steps (Breakout, SpaceInvaders), short of the
issue's "at least 3". Its three other games are where the follow-up looks, at five times the
budget; why these and why 10M is written in the plan below, from what the 2M study showed. The
plan is committed before ``bench/study.py minatar-10m`` submits any run, like every plan here.
"""

from __future__ import annotations

from _markdown import table

GAMES = ("Freeway", "Seaquest", "Asterix")  # run in this order
BUDGET = 10_000_000  # agent steps per run, validation included (5x the 2M study's)
SECTION = "minatar-10m-across-games"
TITLE = "MinAtar at 10M steps: the GA against random search (preregistered)"
PLAN_TITLE = "Preregistration: MinAtar at 10M steps, the follow-up"
# What the 2M study showed on these games (docs/RESULTS.md, its sections): generations run,
# and the means over 5 seeds of the last generation's best training fitness and elite
# validation, and of the final test score. Read from docs/results/minatar-*-generations.csv.
SEEN_AT_2M = [
    ["Freeway", "10", "GA-DNE 41.6, RS 25.0", "GA-DNE 27.8, RS 21.5", "GA-DNE 21.2, RS 20.1"],
    ["Seaquest", "26–59", "GA-DNE 3.0, RS 1.6", "GA-DNE 1.2, RS 0.5", "GA-DNE 0.5, RS 0.4"],
    ["Asterix", "259–268", "GA-DNE 3.0, RS 4.0", "GA-DNE 0.8, RS 1.0", "GA-DNE 0.5, RS 0.5"]]


def plan(arms: dict, seeds: int, settings: dict, alpha: float) -> str:
    s = settings
    seen = table(["game", "generations at 2M", "best training fitness, last generation",
                  "elite validation, last generation", "final test"], SEEN_AT_2M)
    return f"""Written by `python bench/env_plans.py minatar-10m` and committed before any run
of this follow-up was submitted (`bench/study.py minatar-10m`); nothing below is changed after
its runs begin. Its results are the sections that follow, written by `bench/study.py` from the
stored runs (`docs/results/minatar-10m-state.db.xz`), whatever they show.

**Why a follow-up, and why these games.** The preregistered 2M study found the GA beating
random search on 2 of 5 games (Breakout, SpaceInvaders); the issue asks for a budget where it
does on at least 3. It is chosen *after* reading that study, so it is a new study with its own
plan, not a rescue of the old one, and the 2M study's finding stands as it is. On the three
other games the 2M budget bought few generations where episodes are long (Freeway's episodes
last 2,500 steps: 10 generations), and on Freeway and Seaquest the GA's best training episodes and
its elites' validation means were above random search's while their test scores were not
significantly:

{seen}

**Why 10M.** Five times the budget: about 50 generations on Freeway and 1,300 on Asterix
(Breakout's GA, which beat random search at 2M, ran ~700), at a cost one machine affords
across sessions: the 2M study's last games ran at ~27k steps/s over its two workers
(Seaquest, Asterix) and ~55k (Freeway) on an AMD EPYC of family 26, so these 45 runs are
about 4 hours there (older machines of this project were ~4× slower).

**Design.** As the 2M study's in every setting but the budget: {", ".join(GAMES)} in this order
(`MinAtar/<Game>-v1`, sticky actions 0.1, difficulty ramping, the `minatar_cnn` policy), the
same three arms ({", ".join(arms)}), seeds **0–{seeds - 1}** ({seeds * len(arms) * len(GAMES)}
runs; new databases, so these seeds are fresh runs, not continuations [see the correction
below]), **{BUDGET:,} agent steps per run** (validation included),
N = {s['population_size']}, T = {s['truncation']},
σ = {s['sigma']}, C = 3, E = 5, {s['test_episodes']} test episodes on fresh seeds, the final
elite's test mean as each run's score at the compare endpoint's equal-frames rule. Waves of one
seed of all three arms, game after game, resumable across sessions (`--state`).

**Primary contrast: GA-DNE vs RS, per game**, as in the 2M plan: Welch's test, Holm over each
game's three pairs; the GA beats random search on a game when GA-DNE − RS > 0 with adjusted
p < {alpha}. **What it answers.** If it holds on at least one of these games, the GA beats
random search on 3 of MinAtar's 5 games at budgets up to {BUDGET:,} steps (Breakout and
SpaceInvaders at 2M, not rerun at 10M). If on none, that is the finding at 10M.

**Secondary, descriptive.** GA-HNE against GA-DNE and against RS per game (no equivalence
margin). No aggregate over games: three games chosen for being hard at 2M are no sample of the
suite.

**Correction, written after this follow-up's first runs began and before any of its results
was read; nothing of the design above changes.** "Fresh runs, not continuations" is wrong. A
run's draws derive from its seed and its coordinates and the budget enters only where a run
ends, so each 10M run replays its 2M twin generation for generation up to 2M steps (checked:
Freeway GA-DNE seed 0, generations 0–9, the same frames, best fitness and elite validation as
the 2M study's run 61). The 10M test is therefore a *second look* at the same runs on these
games, after a first look at 2M that found nothing; two looks at α = {alpha} each let a false
difference through more often than {alpha}. So beside the plan's criterion, the section also
reads each game at α = {alpha / 2} (Bonferroni over the two looks, a stricter reading). Also
corrected then: "their test scores were not" became "were not significantly" (Freeway's GA-DNE
tested 21.2 against RS's 20.1)."""


def primary(verdicts: dict[str, str | None], adjusted: dict[str, float] | None = None,
            alpha: float = 0.05) -> str:
    """The follow-up's primary contrast over its games (None: not finished), with the pair's
    Holm-adjusted p and the stricter reading at ``alpha / 2`` (the plan's correction)."""
    words = {"a>b": "GA-DNE > RS", "a<b": "RS > GA-DNE", None: "not finished"}
    adjusted = adjusted or {}

    def strict(game: str) -> str:
        p = adjusted.get(game)
        return "–" if p is None else (
            "yes" if verdicts.get(game) == "a>b" and p < alpha / 2 else "no")

    rows = [[g, words.get(verdicts.get(g), "not shown"),
             "–" if adjusted.get(g) is None else f"{adjusted[g]:.3g}", strict(g)] for g in GAMES]
    won = [g for g in GAMES if verdicts.get(g) == "a>b"]
    pending = [g for g in GAMES if verdicts.get(g) is None]
    if pending:
        outcome = (f"**Interim**: GA-DNE beats RS at {BUDGET:,} steps on {len(won)} of these "
                   f"games so far ({', '.join(won) or 'none'}); {', '.join(pending)} to go.")
    elif won:
        outcome = (f"**At {BUDGET:,} steps the GA beats random search on {', '.join(won)}**: "
                   f"with Breakout and SpaceInvaders at 2M, on {2 + len(won)} of MinAtar's 5 "
                   "games at budgets up to 10M (the plan's question: yes).")
    else:
        outcome = (f"**At {BUDGET:,} steps the GA beats random search on none of these "
                   "games**: the plan's question is answered no at this budget.")
    if not pending:  # the correction's reading, beside the plan's, whatever either says
        strict_won = [g for g in GAMES if strict(g) == "yes"]
        outcome += (f" Read at the second look's α = {alpha / 2:g}, it beats random search on "
                    f"{', '.join(strict_won) or 'none'} of these games: on "
                    f"{2 + len(strict_won)} of the 5"
                    + (", so not clearly on 3." if 2 + len(strict_won) < 3 else "."))
    return table(["game", "GA-DNE vs RS (Welch, Holm over the game's pairs)", "p (Holm)",
                  f"GA-DNE > RS at α = {alpha / 2:g}"], rows) + "\n\n" + outcome
