"""Elites: list, download one as an elite document (``hne replay`` reads it), or its weights."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from worker.evolution.elite_file import EliteDocument

from ... import crud
from ...deps import GenerationIndex, ReadAccess, RunId, SessionDep
from ...schemas import ElitePublic
from ..responses import errors

router = APIRouter(prefix="/runs/{run_id}/elites", tags=["elites"])


@router.get("", response_model=list[ElitePublic], dependencies=[ReadAccess])
def list_elites(run_id: RunId, session: SessionDep) -> list[ElitePublic]:
    return [ElitePublic(generation=e.generation, validation_mean=e.validation_mean,
                        validation_std=e.validation_std,
                        genome_length=len(e.genome.get("mutations", [])))
            for e in crud.list_elites(session, run_id)]


@router.get("/latest", response_model=EliteDocument, dependencies=[ReadAccess],
            responses=errors(409))
def latest_elite(run_id: RunId, session: SessionDep) -> EliteDocument:
    return crud.elite_document(session, run_id, None)


@router.get("/{generation}", response_model=EliteDocument, dependencies=[ReadAccess],
            responses=errors(409))
def get_elite(run_id: RunId, generation: GenerationIndex, session: SessionDep) -> EliteDocument:
    return crud.elite_document(session, run_id, generation)


@router.get("/{generation}/weights.safetensors", dependencies=[ReadAccess],
            responses={200: {"content": {"application/octet-stream": {}}}, **errors(409)})
def elite_weights(run_id: RunId, generation: GenerationIndex, session: SessionDep) -> Response:
    """The decoded policy as a ``torch.nn.Sequential`` state dict (PyTorch's layouts), with the
    modules that rebuild it in the file's metadata (the API decodes on demand)."""
    from safetensors.torch import save

    from worker.evolution.decoding import Decoder
    from worker.evolution.encoding import build_encoding
    from worker.evolution.export import metadata, sequential_tensors

    document = crud.elite_document(session, run_id, generation)
    encoding = build_encoding(document.config)
    decoder = Decoder(encoding, checkpoints=document.checkpoint_store())
    params = decoder.policy_params([document.genome_object()])[0]
    arch = encoding.architecture
    body = save(sequential_tensors(arch, params),
                metadata={"run_id": str(run_id), "generation": str(generation),
                          **metadata(arch, document.config.env.id)})
    return Response(body, media_type="application/octet-stream", headers={
        "Content-Disposition":
            f'attachment; filename="run-{run_id}-gen-{generation}.safetensors"'})
