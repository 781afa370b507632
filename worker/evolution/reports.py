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
