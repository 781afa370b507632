"""The config's ``policy`` section: the network whose weights are evolved, and the rules that
tie it to the environment's observations (an mlp reads vectors, the CNNs their frames)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..environments import FRAME_FAMILIES, FRAME_POLICIES, get_spec
from .base import LayerWidth, Strict

DEFAULT_HIDDEN_SIZES = (64, 64)


class PolicyConfig(Strict):
    """The policy network whose weights are evolved."""

    kind: Literal["auto", "mlp", "nature_cnn", "minatar_cnn"] = Field(
        "auto",
        description="'mlp' for vector observations, 'nature_cnn' (the Nature-DQN net) for Atari "
        "frames, 'minatar_cnn' (MinAtar's net: conv 16 3x3, dense 128) for MinAtar's 10x10 "
        "grids; 'auto' picks by environment.",
    )
    hidden_sizes: tuple[LayerWidth, ...] = Field(
        DEFAULT_HIDDEN_SIZES, min_length=0, max_length=8,
        description="MLP only: width of each hidden layer.",
    )
    activation: Literal["tanh", "relu"] = Field(
        "tanh", description="MLP only: hidden-layer nonlinearity (the Nature-DQN uses relu)."
    )
    observation_norm: Literal["none", "running"] = Field(
        "none",
        description="MLP only. 'running': the policy reads clip((obs - mean) / std, -5, 5), "
        "mean and std running statistics of training observations, sampled at "
        "observation_sample_prob of their steps and frozen within a generation, as Salimans "
        "et al. do for ES on MuJoCo (worker/evolution/observation_norm.py; the elite document "
        "carries them). 'none': raw observations, every run made before this field existed.",
    )
    observation_sample_prob: float = Field(
        0.01, gt=0.0, le=1.0,
        description="observation_norm 'running' only: the share of training steps whose "
        "observations update the statistics (Salimans et al.: 0.01).",
    )



def check_policy_fits_env(policy: PolicyConfig, env_id: str) -> None:
    """Refuses a policy that cannot read the environment's observations (a ValueError that
    names the field, as a model validator's must)."""
    spec = get_spec(env_id)
    kind = policy.kind
    if kind not in ("auto", "mlp", spec.policy_kind):
        family = next(f for f, k in FRAME_POLICIES.items() if k == kind)
        article = "an" if FRAME_FAMILIES[family][0] in "AEIOU" else "a"
        raise ValueError(f"policy.kind: {kind} needs {article} {FRAME_FAMILIES[family]} "
                         "environment")
    if policy.observation_norm != "none" and spec.policy_kind != "mlp":
        raise ValueError("policy.observation_norm: only vector observations (an mlp's) "
                         "are normalised")
    if kind == "mlp" and spec.policy_kind != "mlp":
        raise ValueError(f"policy.kind: an mlp cannot read {FRAME_FAMILIES[spec.family]} "
                         f"frames; use {spec.policy_kind}")
