"""Compare runs or groups: curves on a common frames grid with t-interval bands; every run scored
at one frame budget (backend/scoring.py) and its per-seed score returned; per-group intervals,
Holm-adjusted tests, equivalence and power for every pair (backend/comparison.py); rliable's
aggregates per environment and across environments (backend/aggregates.py), and Atari-5's
prediction of the 57-game median where all five of its games were run (backend/atari5.py). A
run that repeats another of its group (the same config and seed: a clone) is left out and named
in ``repeats``: it is the same sample again, not an independent one.

Scores are compared within an environment only. Runs on several environments are scored each
at its environment's budget, drawn and tested per environment (``by_environment``: curves and a
table each, Holm over the pairs of all tables), and put on one scale only by the aggregates'
normalisation: no curve, interval or test pools raw scores of different games.

Every score is a test of the elite at the run's scored generation (backend/crud/tested_scores.py):
the tests missing are asked for and handed to players here, and until they land the answer
says which are pending and gives no verdict (``ready`` false). Each run's validation mean is
kept beside its test, with the difference (``bias``) summarised per group."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, BackgroundTasks, Request

from ... import aggregates, api_player, atari5, comparison, crud, curves, scoring
from ...deps import ReadAccess, SessionDep, SettingsDep
from ...exceptions import InvalidRequestError, NotReadyError
from ...queue import admitter
from ...schemas import CompareRequest
from ..responses import errors

router = APIRouter(tags=["compare"])
MAX_RUNS = 500


def _check_reference(body: CompareRequest, names: list[str], where: str = "") -> None:
    """A percent margin's reference is one of the compared groups (``where``: the
    environment, when the runs are on several): checked before any test has landed."""
    if body.margin is None or body.margin_unit == "points":
        return
    if body.reference is None:
        raise InvalidRequestError("reference: a margin in percent needs a reference group",
                                  field="reference")
    if body.reference not in names:
        raise InvalidRequestError(f"reference: {body.reference!r} is not one of the compared "
                                  f"groups{where} ({', '.join(sorted(names))})",
                                  field="reference")


def _margin(body: CompareRequest, groups: dict[str, list[float]], where: str = ""
            ) -> float | None:
    """The equivalence margin in score points, from the request's margin and unit, the
    reference's mean being that of its tested runs."""
    if body.margin is None or body.margin_unit == "points":
        return body.margin
    if body.reference not in groups:  # every run of the reference group was left out
        raise NotReadyError(f"reference: no run of {body.reference!r} has a test{where}",
                            field="reference")
    mean = abs(sum(groups[body.reference]) / len(groups[body.reference]))
    if mean == 0:
        raise InvalidRequestError(f"reference: {body.reference!r} has mean 0{where}, so a "
                                  "percent margin is 0; give the margin in points",
                                  field="reference")
    return body.margin / 100.0 * mean


def _budget(records: dict[str, list[scoring.RunScores]], at_frames: int | None, env: str,
            environments: int) -> scoring.Budget:
    """One environment's runs' scored generations (``scoring.scored_generations``)."""
    try:
        return scoring.scored_generations(records, at_frames)
    except comparison.ComparisonError as exc:
        where = f" (on {env})" if environments > 1 else ""
        raise InvalidRequestError(f"at_frames: {exc}{where}", field="at_frames") from None


def _bias(scored: dict[str, Any]) -> dict[str, Any]:
    """Per group, validation − test over its tested runs (the winner's curse the validation
    mean carries), with compare's t-interval: descriptive, never a verdict's input."""
    tested = {name: [r["bias"] for r in runs if r["bias"] is not None]
              for name, runs in scored["runs"].items()}
    return {name: comparison.group_summary(bias) for name, bias in tested.items() if bias}


def _table(body: CompareRequest, scored: dict[str, Any], ready: bool, where: str = ""
           ) -> dict[str, Any]:
    """The final-score table of one environment's tested runs, with how they were scored;
    without its statistics (``ready`` false) while a test of the comparison is pending, here
    or on another of its environments (whose pairs are one Holm family with these)."""
    shared = dict(at_frames=scored["at_frames"], tolerance=scored["tolerance"],
                  score=scored["score"], test_episodes=scored["test_episodes"],
                  runs=scored["runs"], pending=scored["pending"], left_out=scored["left_out"],
                  bias=_bias(scored), frames_note=scored["note"], margin_unit=body.margin_unit,
                  margin_given=body.margin, reference=body.reference)
    if not ready:
        return {"ready": False, **shared}
    finals = scored["finals"]
    if not finals:
        reasons = "; ".join(f"run {o['run']}: {o['reason']}" for o in scored["left_out"])
        raise NotReadyError(f"runs: no run has a test to compare{where} ({reasons})",
                            field="runs")
    margin = _margin(body, finals, where)
    try:
        table = comparison.final_score_table(
            finals, test=body.test, margin=margin, plan_effect=body.plan_effect)
    except comparison.ComparisonError as exc:
        raise NotReadyError(f"{exc}{where}", field="runs") from None
    table.update(ready=True, **shared)
    return table


def _curves(body: CompareRequest, records: dict[str, list[scoring.RunScores]]
            ) -> dict[str, Any]:
    """One environment's group curves, or null with the reason: runs whose curves share no
    frame range (a few long Atari generations each) still have final scores to test."""
    try:
        return {"curves": curves.group_curves(
            {name: [(r.frames, r.scores) for r in runs] for name, runs in records.items()},
            points=body.points), "curves_note": None}
    except comparison.ComparisonError as exc:
        return {"curves": None, "curves_note": str(exc)}


def _one_environment(body: CompareRequest, records: dict[str, list[scoring.RunScores]],
                     scored: dict[str, Any], ready: bool) -> dict[str, Any]:
    """Curves and the final-score table of runs that share one environment."""
    return {**_curves(body, records), "final_scores": _table(body, scored, ready),
            "final_scores_note": None, "by_environment": None}


def _several_environments(body: CompareRequest,
                          records: dict[str, dict[str, list[scoring.RunScores]]],
                          scored: dict[str, dict[str, Any]], ready: bool) -> dict[str, Any]:
    """Runs on several environments: no curve or table pools their raw scores (BattleZone's
    thousands beside Double Dunk's −20s would make a mean, an interval and a test of nothing).
    Each environment gets its own curves and table at its own budget, the pairs of all tables
    are Holm-adjusted as one family, and the aggregates compare normalised scores."""
    names = ", ".join(scored)
    scales = (f"the runs are on {len(scored)} environments ({names}), and a score point "
              "means something else on each")
    if body.margin is not None and body.margin_unit == "points":
        raise InvalidRequestError(f"margin_unit: {scales}; give the margin in percent of a "
                                  "reference group (each environment's own mean)",
                                  field="margin_unit")
    if body.plan_effect is not None:
        raise InvalidRequestError(f"plan_effect: {scales}; plan the seeds on one "
                                  "environment's runs", field="plan_effect")
    budget = (f"at the {body.at_frames:,} frames asked for" if body.at_frames is not None
              else "each at its own frame budget (the fewest frames one of its runs used)")
    by_environment = {env: {**_curves(body, records[env]),
                            "final_scores": _table(body, env_scored, ready, f" on {env}")}
                      for env, env_scored in scored.items()}
    if ready:
        comparison.adjust_tables([entry["final_scores"] for entry in by_environment.values()])
    return {"curves": None,
            "curves_note": f"the runs are on {len(scored)} environments ({names}), whose scores "
                           "share no axis; each environment's curve is drawn on its own",
            "final_scores": None,
            "final_scores_note": f"the runs are on {len(scored)} environments ({names}), "
                                 f"scored {budget} and tested in a table each "
                                 "(by_environment), with Holm's adjustment over the pairs of "
                                 "all of them; raw scores of different environments are not "
                                 "pooled",
            "by_environment": by_environment}


@router.post("/compare", dependencies=[ReadAccess], responses=errors(404, 409))
def compare(body: CompareRequest, request: Request, session: SessionDep,
            settings: SettingsDep, background: BackgroundTasks) -> dict[str, Any]:
    if not body.runs and not body.groups:
        raise InvalidRequestError("runs: give run ids or groups to compare", field="runs")
    chosen = crud.compared_runs(session, body.runs, body.groups)
    if body.by == "method":
        chosen = crud.by_method(chosen)
    members, repeats = crud.without_repeats(chosen)
    if sum(len(v) for v in members.values()) > MAX_RUNS:
        raise InvalidRequestError(f"runs: at most {MAX_RUNS} runs at once", field="runs")
    # Runs grouped by environment first: a game's scores are compared with that game's only,
    # each environment at its own frame budget (the fewest frames any of its runs used).
    records: dict[str, dict[str, list[scoring.RunScores]]] = {}
    for name, runs in members.items():
        for run in runs:
            generations, frames, scores = crud.elite_curve(session, run.id)
            if len(frames) == 0:
                raise NotReadyError(f"runs: run {run.id} has no generations yet",
                                    field="runs")
            records.setdefault(run.config["env"]["id"], {}).setdefault(name, []).append(
                scoring.RunScores(run.id, run.seed, generations, frames, scores))
    environments = sorted(records)
    budgets = {env: _budget(records[env], body.at_frames, env, len(environments))
               for env in environments}
    for env in environments:  # before any test is asked for: a bad request asks for none
        _check_reference(body, list(records[env]),
                         f" on {env}" if len(environments) > 1 else "")
    episodes = crud.test_episodes(
        body.test_episodes, [run for runs in members.values() for run in runs], settings)
    scored, admit = {}, admitter(settings)
    for env in environments:
        scored[env], asked = crud.scored_at_budget(
            session, settings, admit, records[env], budgets[env], episodes)
        for replay in asked:
            api_player.hand_out(settings, request.app.state.sessions, background, replay)
    ready = not any(scored[env]["pending"] for env in environments)  # no partial verdict
    result: dict[str, Any] = {"environments": environments}
    if len(environments) == 1:
        result.update(_one_environment(body, records[environments[0]],
                                       scored[environments[0]], ready))
    else:
        result.update(_several_environments(body, records, scored, ready))
    by_env = {env: scored[env]["finals"] for env in environments
              if ready and scored[env]["finals"]}
    result["aggregates"] = {"per_environment": aggregates.per_environment(by_env),
                            "across_environments": aggregates.across_environments(by_env),
                            "atari5": atari5.predicted_medians(by_env)}
    result["groups"] = {name: [r.id for r in runs] for name, runs in members.items()}
    result["repeats"] = repeats
    result["repeats_note"] = "; ".join(
        f"run {r['run']} repeats run {r['repeats']} (the same config and seed) and is "
        f"counted once in {r['group']}" for r in repeats) or None
    return result
