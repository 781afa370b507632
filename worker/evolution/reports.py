"""What a generation yields: plain, JSON-serialisable records for the caller to store or show."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field

QUANTILES = (0.05, 0.25, 0.75, 0.95)


class TensorStats(BaseModel):
    """Distribution of one tensor's values (see weight_stats.py)."""

    name: str
    count: int
    mean: float
    std: float
    min: float
    max: float
    quantiles: dict[str, float]
    hist_low: float
    hist_high: float
    hist_counts: list[int]
    underflow: int
    overflow: int


class FitnessSummary(BaseModel):
    max: float
    mean: float
    median: float
    std: float
    min: float
    q05: float
    q25: float
    q75: float
    q95: float

    @classmethod
    def of(cls, values: list[float]) -> FitnessSummary:
        a = np.asarray(values, dtype=np.float64)
        q05, q25, q75, q95 = np.quantile(a, QUANTILES)
        return cls(max=float(a.max()), mean=float(a.mean()), median=float(np.median(a)),
                   std=float(a.std()), min=float(a.min()), q05=float(q05), q25=float(q25),
                   q75=float(q75), q95=float(q95))


class CandidateScore(BaseModel):
    """One elite candidate's re-evaluation."""

    index: int = Field(description="Index in the population; -1 for the previous elite "
                       "when it is not part of the population (random search).")
    training_fitness: float | None
    validation_mean: float
    validation_std: float


class GenerationReport(BaseModel):
    kind: str = "generation"
    generation: int
    algorithm: str
    encoding: str
    population_size: int
    fitness: list[float] = Field(description="Training fitness of every individual, in order.")
    summary: FitnessSummary
    elite: dict = Field(description="The elite genome (seed list document).")
    elite_index: int = Field(description="The elite's index in this population, or -1.")
    elite_validation_mean: float
    elite_validation_std: float
    elite_validation_returns: list[float]
    validation_seeds: list[int]
    candidates: list[CandidateScore]
    frames_evaluation: int
    frames_validation: int
    frames_generation: int
    frames_total: int
    episodes_generation: int
    evaluation_wall_s: float
    validation_wall_s: float
    decode_wall_s: float
    genome_size: int
    policy_params: int
    done: bool = Field(description="True for the run's last generation.")
    layer_scales: dict[str, float] = Field(
        default_factory=dict, description="HNE: the elite lineage's derived per-layer factors.")
    weight_stats: list[TensorStats] = Field(
        default_factory=list, description="The elite's policy weights, layer by layer.")
    genome_stats: list[TensorStats] = Field(
        default_factory=list, description="HNE: the elite's H parameters and z vectors.")
    direct_init_stats: list[TensorStats] = Field(
        default_factory=list,
        description="Generation 0 only: the direct encoding's init distribution of each layer.")
    algorithm_stats: dict[str, float] = Field(
        default_factory=dict,
        description="What the algorithm reports of its own update (OpenAI-ES: grad_norm, "
        "update_ratio, mean_norm); empty for the Deep GA and random search.")


class TestReport(BaseModel):
    kind: str = "test"
    generation: int
    elite: dict
    test_mean: float
    test_std: float
    test_returns: list[float]
    test_seeds: list[int]
    frames_test: int
    wall_s: float


# Above these, generation 0 is handicapped (docs/RESULTS.md, "What the initial policies do"):
CORRELATED_CHUNKS = 0.25  # a relu hypernetwork's chunks correlate ~0.5, independent ones 0
SATURATED = 3.0  # mean |pre-activation|: the direct init gives ~0.3-1; tanh(3) = 0.995


class LayerProbe(BaseModel):
    """One layer of the probed initial policies (medians over the policies)."""

    name: str
    chunk_correlation: float | None = Field(
        description="Mean correlation between pairs of the layer's chunks: 0 for independently "
        "drawn weights, about 0.5 for a relu hypernetwork's; null for a layer of one chunk.")
    mean_abs_preactivation: float = Field(
        description="Mean |pre-activation| on the observations; the direct init gives about "
        "0.3-1, far above that tanh saturates and the layer ignores its input.")


class InitialPolicies(BaseModel):
    """What generation 0's policies do with their inputs, before any evolution: the figures
    that showed the relu hypernetwork's Nature-DQNs press one button whatever the screen."""

    policies: int = Field(description="Policies probed: the first ones of generation 0.")
    observations: int = Field(description="Observations each was shown, from random play.")
    chunk_size: int = Field(description="The weights per chunk the correlation compares.")
    layers: list[LayerProbe]
    single_action: int | None = Field(
        description="Probed policies that pick the same action on every observation "
        "(discrete actions only).")
    distinct_actions: float | None = Field(
        description="Median number of distinct actions picked (discrete actions only).")
    output_ratio: float | None = Field(
        description="Median of the outputs' spread across observations ÷ their spread across "
        "actions: well below 1, the same action wins whatever the input.")

    def warnings(self, relu_hyper: bool = False) -> list[str]:
        """What the probe says a researcher should know, each naming its field."""
        found = []
        hint = " (hyper.form 'linear' or 'tanh' does not)" if relu_hyper else ""
        correlated = [layer.name for layer in self.layers
                      if (layer.chunk_correlation or 0.0) > CORRELATED_CHUNKS]
        if correlated:
            found.append(f"initial_policies: the chunks of layer(s) {', '.join(correlated)} "
                         f"correlate above {CORRELATED_CHUNKS}: generation 0's weights repeat "
                         f"one pattern{hint}")
        saturated = [layer.name for layer in self.layers[:-1]  # the logits may be large
                     if layer.mean_abs_preactivation > SATURATED]
        if saturated:
            found.append(f"initial_policies: layer(s) {', '.join(saturated)} have mean "
                         f"|pre-activation| above {SATURATED:g}: their units saturate and "
                         "ignore the input")
        if self.single_action is not None and 2 * self.single_action > self.policies:
            found.append(f"initial_policies: {self.single_action} of {self.policies} probed "
                         f"policies pick the same action on all {self.observations} "
                         "observations: evolution starts from policies that ignore what they "
                         "see")
        return found
