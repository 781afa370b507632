"""Compare runs or groups: curves on a common frames grid with 95% bootstrap bands, and the
final scores with a significance test and effect size between every pair of groups. A run that
repeats another of its group (the same config and seed: a clone) is left out and named in
``repeats``: it is the same sample again, not an independent one."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter

from ... import comparison, crud
from ...deps import ReadAccess, SessionDep
from ...exceptions import InvalidRequestError, NotReadyError
from ...schemas import CompareRequest
from ..responses import errors

router = APIRouter(tags=["compare"])
MAX_RUNS = 500


@router.post("/compare", dependencies=[ReadAccess], responses=errors(404, 409))
def compare(body: CompareRequest, session: SessionDep) -> dict[str, Any]:
    if not body.runs and not body.groups:
        raise InvalidRequestError("runs: give run ids or groups to compare", field="runs")
    chosen = crud.compared_runs(session, body.runs, body.groups)
    if body.by == "method":
        chosen = crud.by_method(chosen)
    members, repeats = crud.without_repeats(chosen)
    if sum(len(v) for v in members.values()) > MAX_RUNS:
        raise InvalidRequestError(f"runs: at most {MAX_RUNS} runs at once", field="runs")
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    finals: dict[str, list[float]] = {}
    for name, runs in members.items():
        for run in runs:
            frames, scores = crud.elite_curve(session, run.id)
            if len(frames) == 0:
                raise NotReadyError(f"runs: run {run.id} has no generations yet",
                                    field="runs")
            curves.setdefault(name, []).append((frames, scores))
            final = run.test_score if run.test_score is not None else float(scores[-1])
            finals.setdefault(name, []).append(final)
    # Runs whose curves share no frame range (a few long Atari generations each) still have
    # final scores to test: the curves are then null, with the reason beside them.
    result: dict[str, Any] = {"curves": None, "curves_note": None, "final_scores": None}
    try:
        result["curves"] = comparison.group_curves(curves, points=body.points)
    except comparison.ComparisonError as exc:
        result["curves_note"] = str(exc)
    try:
        result["final_scores"] = comparison.final_score_table(finals, test=body.test)
    except comparison.ComparisonError as exc:
        raise NotReadyError(str(exc), field="runs") from None
    if result["curves"] is None and result["final_scores"] is None:
        raise NotReadyError(result["curves_note"], field="runs")
    result["groups"] = {name: [r.id for r in runs] for name, runs in members.items()}
    result["repeats"] = repeats
    result["repeats_note"] = "; ".join(
        f"run {r['run']} repeats run {r['repeats']} (the same config and seed) and is "
        f"counted once in {r['group']}" for r in repeats) or None
    return result
