"""A run's generations (incremental, field selection, downsampling, CSV) and weight statistics."""

from __future__ import annotations

import csv
import io
from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import Response

from ... import crud
from ...deps import MAX_ID, ReadAccess, RunId, SessionDep
from ...schemas import GENERATION_FIELDS, GenerationList, WeightStatPublic

router = APIRouter(prefix="/runs/{run_id}", tags=["generations"])
MAX_POINTS = 100_000
_NAME = "|".join(GENERATION_FIELDS)
# The pattern is the contract: a client generated from the document never sends an unknown
# field (the store still names an unknown one, for clients that do not read the pattern).
Fields = Annotated[str | None, Query(
    max_length=1000, pattern=f"^({_NAME})(,({_NAME}))*$",
    description="Comma-separated fields (of: " + ", ".join(GENERATION_FIELDS) + "); "
    "'fitness' adds the array.")]


def _fields(fields: str | None) -> list[str] | None:
    return [f.strip() for f in fields.split(",") if f.strip()] if fields else None


@router.get("/generations", response_model=GenerationList, dependencies=[ReadAccess])
def generations(
    run_id: RunId, session: SessionDep,
    since: int | None = Query(None, ge=-1, le=MAX_ID,
                               description="Only generations after this index."),
    fields: Fields = None,
    max_points: int | None = Query(None, ge=2, le=MAX_POINTS,
                                   description="Thin evenly to at most this many rows."),
) -> GenerationList:
    items, total, downsampled = crud.list_generations(
        session, run_id, since=since, fields=_fields(fields), max_points=max_points)
    return GenerationList(items=items, total=total, downsampled=downsampled)


def _flat(row: dict) -> dict:
    """One CSV row: a dict field (summary, layer_scales) as one column per key
    ("summary.q05"), a list (fitness) joined with ';', so that pandas reads every number."""
    out = {}
    for key, value in row.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = ";".join(map(str, value)) if isinstance(value, list) else value
    return out


@router.get("/generations.csv", dependencies=[ReadAccess],
            responses={200: {"content": {"text/csv": {}}}})
def generations_csv(run_id: RunId, session: SessionDep,
                    fields: Fields = None) -> Response:
    items, _total, _ = crud.list_generations(session, run_id, fields=_fields(fields))
    rows = [_flat(row) for row in items]
    out = io.StringIO()
    columns = list(rows[0]) if rows else (_fields(fields) or ["index"])
    writer = csv.DictWriter(out, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return Response(out.getvalue(), media_type="text/csv", headers={
        "Content-Disposition": f'attachment; filename="run-{run_id}-generations.csv"'})


@router.get("/weight-stats", response_model=list[WeightStatPublic], dependencies=[ReadAccess])
def weight_stats(run_id: RunId, session: SessionDep,
                 generation: int | None = Query(None, ge=0, le=MAX_ID)
                 ) -> list[WeightStatPublic]:
    return [WeightStatPublic.model_validate(w)
            for w in crud.list_weight_stats(session, run_id, generation)]
