"""The config's ``hyper`` section: HNE's hypernetwork, with the paper's sizes (what sizing
'explicit' falls back to, and the presets' paper settings) and what a stored config written
before its newer fields existed meant."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, ValidationInfo, field_validator

from .base import LayerWidth, Strict

HyperForm = Literal["relu", "linear", "tanh"]
DEFAULT_HYPER_FORM: HyperForm = "linear"  # measured: bench/hne_initial_policies.py
# What a config written before these fields existed meant (an absent field means the old
# behaviour): stored configs and elite documents lacking them are read with these values.
LEGACY_HYPER = {"form": "relu", "sizing": "explicit", "mutation_scale": "absolute",
                "forward": "materialised"}
PAPER_Z_DIM, PAPER_HYPER_HIDDEN, PAPER_HYPER_CHUNK = 32, (128, 128), 256


class HyperConfig(Strict):
    """HNE: a static hypernetwork H generates the policy's weights, chunk by chunk, from one
    embedding z per chunk (Ha, Dai & Le 2016); the genome holds H and the z vectors."""

    form: HyperForm = Field(
        DEFAULT_HYPER_FORM,
        description="H's hidden layers. 'linear': no nonlinearity, Ha, Dai & Le's static "
        "hypernetwork: independent z give uncorrelated chunks (a layer's chunks span z_dim "
        "directions). 'tanh': tanh, zero biases, an odd function, so uncorrelated chunks too. "
        "'relu': "
        "relu, He init, zero biases, the form of every HNE run made before this field existed "
        "(its chunks correlate about 0.5 at initialisation, the arc-cosine kernel).",
    )
    sizing: Literal["auto", "explicit"] = Field(
        "auto",
        description="'auto': z_dim, hidden_sizes and chunk_size are chosen for the policy so "
        "that the genome is at most a quarter of the policy's parameters (leave them unset); "
        "'explicit': they are used as given (unset: the paper's 32, 128-128, 256).",
    )
    z_dim: int | None = Field(
        None, ge=1, le=1024, description="Length of each chunk's embedding z (sizing "
        "'explicit'; unset: 32).")
    hidden_sizes: tuple[LayerWidth, ...] | None = Field(
        None, min_length=1, max_length=4,
        description="Widths of H's hidden layers (sizing 'explicit'; unset: the paper's Table "
        "2, 128-128).",
    )
    chunk_size: int | None = Field(
        None, ge=1, le=65_536,
        description="Weights generated per z: each policy layer is cut into chunks of this size, "
        "the last one truncated (sizing 'explicit'; unset: 256).",
    )
    generate_biases: bool = Field(
        False,
        description="Generate the policy's biases too; by default they are evolved directly "
        "(mutated with H).",
    )
    z_mutation_prob: float = Field(
        0.5, ge=0.0, le=1.0,
        description="Probability that a mutation touches the z vectors rather than H (the "
        "paper's 'z_v evolution P').",
    )
    mutation_scale: Literal["policy", "absolute"] = Field(
        "policy",
        description="How sigma is applied to H and z. 'policy': each lineage derives, from its "
        "initial genome, the sigma of each target whose mutation moves the generated weight "
        "layers by the same median relative step as a direct-encoding mutation of sigma moves "
        "the direct ones (the sigma used is stored in every mutation); 'absolute': sigma as "
        "given on H and z alike, every run made before this field existed (its z steps are "
        "~0.1x a DNE step on classic-control MLPs). Hyper-ES scales its noise per part the "
        "same way.",
    )
    sigma_h: float | None = Field(
        None, gt=0.0, le=10.0, description="Mutation power on H (and direct biases), used as "
        "given whatever mutation_scale says; None: from sigma.",
    )
    sigma_z: float | None = Field(
        None, gt=0.0, le=10.0, description="Mutation power on the z vectors, used as given "
        "whatever mutation_scale says; None: from sigma.",
    )
    forward: Literal["factored", "materialised"] = Field(
        "factored",
        description="How the policy's forward reads the generated dense layers. 'factored': "
        "through H's last layer, never forming the weights (a step reads ~7.5x fewer numbers "
        "on the Nature-DQN; worker/evolution/factored.py); 'materialised': the weights are "
        "generated and multiplied, every run made before this field existed. The two differ "
        "in the last bits of every product, so a run keeps the one it was made with.",
    )
    scale_mode: Literal["auto", "constant"] = Field(
        "auto",
        description="'auto': a per-layer factor, derived at initialisation, makes each generated "
        "layer's std equal the direct encoding's init std; 'constant': one factor for all.",
    )
    scale_constant: float = Field(
        0.1, gt=0.0, le=1000.0,
        description="The single multiplication constant of scale_mode='constant' (the paper's).",
    )

    @field_validator("z_dim", "hidden_sizes", "chunk_size")
    @classmethod
    def _unset_when_auto(cls, value: Any, info: ValidationInfo) -> Any:
        if value is not None and info.data.get("sizing") == "auto":  # sizing is read first
            raise ValueError("chosen by sizing 'auto'; leave it unset, or set sizing to "
                             "'explicit'")
        return value
