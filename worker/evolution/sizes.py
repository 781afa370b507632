"""Parameter counts of a run, without torch: what the API stores with each run it creates."""

from __future__ import annotations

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
