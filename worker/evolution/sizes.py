"""Parameter counts of a run, without torch: what the API stores with each run it creates."""

from __future__ import annotations

from pydantic import BaseModel, Field

from .architecture import build_architecture
from .config import RunConfig
from .hyper_layout import HyperLayout


def parameter_counts(config: RunConfig) -> tuple[int, int]:
    """(genome size, policy parameters): equal for the direct encoding, not for HNE."""
    architecture = build_architecture(config)
    if config.encoding == "hyper":
        return HyperLayout(architecture, config.hyper).genome_size, architecture.num_params
    return architecture.num_params, architecture.num_params


def size_warnings(encoding: str, genome_size: int, policy_params: int) -> list[str]:
    """A hypernetwork that compresses nothing: said before a run starts and on its page."""
    if encoding == "hyper" and genome_size > policy_params:
        return [f"hyper: the genome ({genome_size:,} parameters) is larger than the policy it "
                f"generates ({policy_params:,}): the hypernetwork compresses nothing here; "
                "hyper.sizing 'auto' makes it at least 4x smaller"]
    return []


class ChunkSpace(BaseModel):
    """What one H can express: the space a layer's chunks are drawn from (HNE only)."""

    form: str = Field(description="H's form (hyper.form).")
    chunk_size: int = Field(description="Weights per chunk.")
    z_dim: int = Field(description="The length of each chunk's embedding.")
    dimension: int = Field(
        description="The dimension of the set every chunk lies in: an affine subspace for the "
        "linear form (so a layer's matrix of chunks has rank at most dimension + 1), a "
        "dimension-dimensional surface for tanh and relu.")
    linear: bool = Field(description="The bound is a subspace (the linear form).")
    compression: float = Field(description="Policy parameters per genome parameter.")
    text: str = Field(description="The same, in a sentence.")


def chunk_space(config: RunConfig) -> ChunkSpace | None:
    """Where an HNE policy's chunks live: with ``form 'linear'`` a chunk is ``A z + c`` for one
    matrix A of rank at most min(z_dim, H's narrowest hidden width), so every chunk of a layer
    lies in a subspace of that dimension, whatever is evolved (on the classic-control MLPs each
    32-weight chunk in a 4-dimensional one). None for the direct encoding."""
    if config.encoding != "hyper":
        return None
    architecture = build_architecture(config)
    layout = HyperLayout(architecture, config.hyper)
    linear = config.hyper.form == "linear"
    dimension = min(layout.z_dim, *layout.hidden_sizes) if linear else layout.z_dim
    dimension = min(dimension, layout.chunk_size)
    compression = architecture.num_params / layout.genome_size
    where = (f"in a {dimension}-dimensional affine subspace (a layer's matrix of chunks has rank "
             f"≤ {dimension + 1} of {layout.chunk_size})" if linear
             else f"on a {dimension}-dimensional surface ({config.hyper.form} H of z)")
    size = (f"{compression:.1f}× smaller than" if compression >= 1
            else f"{1 / compression:.1f}× larger than")
    return ChunkSpace(
        form=config.hyper.form, chunk_size=layout.chunk_size, z_dim=layout.z_dim,
        dimension=dimension, linear=linear, compression=compression,
        text=f"{layout.describe()}: each chunk of {layout.chunk_size} weights lies {where}; "
             f"the genome is {size} the policy.")
