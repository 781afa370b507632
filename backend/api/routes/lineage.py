"""An elite's lineage (its ancestor in every generation, checked against its seed list) and a
generation's family tree (the previous top T and their children), Deep GA runs only."""

from __future__ import annotations

from fastapi import APIRouter, Query

from ... import crud
from ...deps import MAX_ID, GenerationIndex, ReadAccess, RunId, SessionDep
from ...schemas import FamilyPublic, LineagePublic
from ..responses import errors

router = APIRouter(prefix="/runs/{run_id}", tags=["lineage"])


@router.get("/lineage", response_model=LineagePublic, dependencies=[ReadAccess],
            responses=errors(404, 409))
def elite_lineage(run_id: RunId, session: SessionDep,
                  generation: int | None = Query(None, ge=0, le=MAX_ID, description="The "
                                                 "elite of this generation (default: the "
                                                 "latest).")) -> LineagePublic:
    return LineagePublic.model_validate(crud.elite_lineage(session, run_id, generation))


@router.get("/generations/{generation}/family", response_model=FamilyPublic,
            dependencies=[ReadAccess], responses=errors(404, 409))
def generation_family(run_id: RunId, generation: GenerationIndex, session: SessionDep,
                      elite: int | None = Query(None, ge=0, le=MAX_ID, description="Draw "
                                                "the line of this generation's elite "
                                                "(default: the latest).")) -> FamilyPublic:
    return FamilyPublic.model_validate(
        crud.generation_family(session, run_id, generation, elite))
