"""RL-aware aggregates of final scores, after Agarwal et al. (NeurIPS 2021), "Deep reinforcement
learning at the edge of the statistical precipice", through their library ``rliable``: the
interquartile mean (IQM) with stratified-bootstrap intervals, the probability of improvement
P(X > Y), and performance profiles (the fraction of runs scoring above each threshold).

Per environment on raw scores, and across environments on normalised scores, (score − random) /
(reference − random) with each environment's anchors (``EnvSpec.random_score`` and
``reference_score``): 0 is a random policy, 1 the reference (Atari: human; classic control and
Box2D: gymnasium's solved threshold).

A bootstrap interval is only drawn where it is valid (DESIGN.md §4): with at least
``MIN_RUNS_FOR_BOOTSTRAP`` runs per group (over all environments: that is rliable's stratified
bootstrap across tasks); below that the point estimates stand alone and ``ci_note`` says why.
rliable resamples with the global ``np.random`` whatever ``random_state`` it is given (1.2.0), so
each call here seeds it under a lock and restores its state: the same runs give the same
intervals, and no other code's draws shift.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from worker.evolution.environments import ENVIRONMENTS

MIN_RUNS_FOR_BOOTSTRAP = 10
REPS = 2000
"""Bootstrap replications: rliable's default for performance profiles; each is a Python call."""
SEED = 0
PROFILE_POINTS = 21
CI_METHOD = "stratified bootstrap (rliable, percentile, 2,000 resamples)"
_GLOBAL_RNG = threading.Lock()


def _seeded(call: Callable[[], Any]) -> Any:
    """Run ``call`` with the global numpy RNG seeded, then put its state back."""
    with _GLOBAL_RNG:
        state = np.random.get_state()
        np.random.seed(SEED)
        try:
            return call()
        finally:
            np.random.set_state(state)


def _pairs(names: list[str]) -> list[tuple[str, str]]:
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]


def _iqm(scores: np.ndarray) -> float:
    """rliable's IQM (scipy's trim_mean cutting 25% each side, over all runs and tasks) without
    scipy's per-call argument checks, which cost more than the mean itself at 2,000 calls."""
    ordered = np.sort(scores, axis=None)
    cut = int(0.25 * ordered.size)
    return float(ordered[cut:ordered.size - cut].mean())


def _improvement(x: np.ndarray, y: np.ndarray) -> float:
    """rliable's probability of improvement, P(X > Y) + ½·P(X = Y) per task averaged over
    tasks, vectorised over run pairs: the same number as ``metrics.probability_of_improvement``
    (a Mann-Whitney U over n·m) at a thousandth of its cost, which matters 2,000 times a pair."""
    wins = x[:, None, :] > y[None, :, :]
    ties = x[:, None, :] == y[None, :, :]
    return float(np.mean(wins + 0.5 * ties))


def aggregate(matrices: dict[str, np.ndarray], taus: np.ndarray) -> dict[str, Any]:
    """IQM, probability of improvement and performance profile of each group's (runs × tasks)
    score matrix; intervals when every group has ``MIN_RUNS_FOR_BOOTSTRAP`` scores or more."""
    from rliable import library, metrics

    names = sorted(matrices)
    fewest = min(m.size for m in matrices.values())
    intervals = fewest >= MIN_RUNS_FOR_BOOTSTRAP
    iqm = {name: float(metrics.aggregate_iqm(matrices[name])) for name in names}
    profiles = {name: [float(np.mean(matrices[name] > tau)) for tau in taus] for name in names}
    improvement = {(a, b): float(metrics.probability_of_improvement(matrices[a], matrices[b]))
                   for a, b in _pairs(names)}
    iqm_ci: dict[str, Any] = {}
    poi_ci: dict[tuple[str, str], Any] = {}
    if intervals:
        _, iqm_ci = _seeded(lambda: library.get_interval_estimates(
            matrices, lambda x: np.array([_iqm(x)]), reps=REPS))
        _, poi_ci = _seeded(lambda: library.get_interval_estimates(
            {pair: [matrices[pair[0]], matrices[pair[1]]] for pair in improvement},
            lambda x, y: np.array([_improvement(x, y)]), reps=REPS))

    def ci(found: dict, key: Any) -> dict[str, float | None]:
        low, high = (float(found[key][0][0]), float(found[key][1][0])) if key in found \
            else (None, None)
        return {"ci_low": low, "ci_high": high}

    return {
        "ci_method": CI_METHOD if intervals else None,
        "ci_note": None if intervals else (
            f"none drawn: a group has {fewest} score(s), and a bootstrap interval is only "
            f"trusted from {MIN_RUNS_FOR_BOOTSTRAP} (at 3–5 seeds it covers far less than 95%)"),
        "iqm": {name: {"value": iqm[name], **ci(iqm_ci, name)} for name in names},
        "improvement": [{"a": a, "b": b, "p": improvement[(a, b)], **ci(poi_ci, (a, b))}
                        for a, b in improvement],
        "profile": {"taus": taus.tolist(), "groups": profiles},
    }


def per_environment(scores: dict[str, dict[str, list[float]]]) -> dict[str, Any]:
    """``{env: {group: scores}}`` → ``{env: aggregate}`` on raw scores (runs × 1 task)."""
    out = {}
    for env, groups in scores.items():
        every = np.concatenate([np.asarray(v, dtype=np.float64) for v in groups.values()])
        taus = np.linspace(every.min(), every.max(), PROFILE_POINTS)
        out[env] = aggregate({g: np.asarray(v, dtype=np.float64)[:, None]
                              for g, v in groups.items()}, taus)
    return out


def normalised(env: str, values: list[float]) -> np.ndarray | None:
    """Scores as (score − random) / (reference − random), or None without both anchors."""
    spec = ENVIRONMENTS.get(env)
    if spec is None or spec.random_score is None or spec.reference_score is None:
        return None
    return (np.asarray(values, dtype=np.float64) - spec.random_score) / (
        spec.reference_score - spec.random_score)


def across_environments(scores: dict[str, dict[str, list[float]]]) -> dict[str, Any] | None:
    """The aggregates over every environment with anchors, on normalised scores, for the groups
    that have runs on all of them (rliable's stratified bootstrap needs a rectangle of runs ×
    environments: groups run elsewhere only, and runs beyond the fewest any group has on an
    environment, are left out and named). None when fewer than two environments or no group
    qualify."""
    anchored = sorted(env for env in scores if normalised(env, [0.0]) is not None)
    groups = sorted(set.intersection(*(set(scores[env]) for env in anchored))) if anchored else []
    if len(anchored) < 2 or not groups:
        return None
    k = min(len(scores[env][g]) for env in anchored for g in groups)
    matrices = {g: np.stack([normalised(env, scores[env][g][:k]) for env in anchored], axis=1)
                for g in groups}
    result = aggregate(matrices, np.linspace(0.0, 1.0, PROFILE_POINTS))
    notes = []
    if len(anchored) < len(scores):
        notes.append("left out, having no score anchors: "
                     + ", ".join(sorted(set(scores) - set(anchored))))
    elsewhere = sorted({g for env in anchored for g in scores[env]} - set(groups))
    if elsewhere:
        notes.append("left out, not run on every environment: " + ", ".join(elsewhere))
    if any(len(scores[env][g]) > k for env in anchored for g in groups):
        notes.append(f"{k} run(s) per group and environment are used, the fewest any has "
                     "(a stratified bootstrap needs the same count per environment)")
    return {"environments": anchored, "runs_per_environment": k,
            "normalisation": "(score − random) / (reference − random)",
            "note": "; ".join(notes) or None, **result}
