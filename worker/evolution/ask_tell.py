"""What every algorithm shares: its phases, the work it asks for, and the interface it keeps.

An algorithm owns no environment and does no I/O. The caller loops::

    state = algorithm.init()
    while not state.done:
        task = algorithm.ask(state)          # genomes and the episode seeds to run them on
        result = evaluate(task)              # anywhere: in-process, or fanned out over RQ
        state, report = algorithm.tell(state, task, result)

The state is a pydantic model: persist it (``model_dump(mode="json")``) between any two calls,
read it back with ``algorithm.load_state`` and resume. This is evosax's ask/tell with explicit
state (Lange 2022), for seed-list genomes whose evaluation may be fanned out over a queue.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Any, Protocol

from pydantic import BaseModel, ConfigDict, PlainSerializer, PlainValidator

from .config import RunConfig
from .encoding import Encoding
from .environments import get_spec
from .evaluation import EvaluationResult
from .genome import Genome
from .observation_norm import ObservationNorm, ObservationStats
from .reports import GenerationReport, TestReport


def _genome_in(value: Any) -> Genome:
    return value if isinstance(value, Genome) else Genome.from_dict(value)


GenomeField = Annotated[Genome, PlainValidator(_genome_in), PlainSerializer(Genome.to_dict)]


class Phase(StrEnum):
    EVALUATE = "evaluate"
    VALIDATE = "validate"
    TEST = "test"
    DONE = "done"


class EvaluationTask(BaseModel):
    """Work for an evaluator: run ``seeds[i]`` episodes of ``genomes[i]``."""

    model_config = ConfigDict(frozen=True)

    phase: Phase
    generation: int
    genomes: list[GenomeField]
    seeds: list[list[int]]
    # policy.observation_norm 'running': what the policies' inputs are normalised by in this
    # generation, and the share of steps whose observations are sampled (training only).
    observation_norm: ObservationNorm | None = None
    observation_sample_prob: float = 0.0

    def chunks(self, size: int) -> list[EvaluationTask]:
        """The task cut into pieces of at most ``size`` genomes (results concatenate back)."""
        return [self.chunk(k, size) for k in range(self.n_chunks(size))]

    def n_chunks(self, size: int) -> int:
        return -(-len(self.genomes) // size)

    def chunk(self, k: int, size: int) -> EvaluationTask:
        """Piece ``k`` of ``chunks(size)``, cut alone: a chunk job of a 10,000-genome phase
        copies its 8 genomes, not the 1,250 pieces (py-spy: a quarter of such a job's time)."""
        if not 0 <= k < self.n_chunks(size):
            raise IndexError(f"chunk {k} of a task of {self.n_chunks(size)}")
        return self.model_copy(update={"genomes": self.genomes[k * size:(k + 1) * size],
                                       "seeds": self.seeds[k * size:(k + 1) * size]})


class PhaseState(BaseModel):
    """What every algorithm's state holds: where the run is, the pending phase's fitness, the
    elite, and the frames and times of the generation not reported yet."""

    generation: int = 0
    phase: Phase = Phase.EVALUATE
    fitness: list[float] | None = None  # the evaluated population's, until it is reported
    elite: GenomeField | None = None
    frames_total: int = 0
    frames_evaluation: int = 0  # this generation's evaluation frames, until it is reported
    evaluation_wall_s: float = 0.0
    decode_wall_s: float = 0.0
    elite_validation_mean: float | None = None
    # policy.observation_norm 'running': the statistics this generation's policies read (of
    # generations before it), and what its evaluation sampled, joined at the next generation.
    observation_stats: ObservationStats | None = None
    observation_pending: ObservationStats | None = None

    @property
    def done(self) -> bool:
        return self.phase == Phase.DONE


def with_observations(config: RunConfig, state: PhaseState, task: EvaluationTask
                      ) -> EvaluationTask:
    """``task`` with the generation's normaliser, and sampling in its training phase."""
    if config.policy.observation_norm == "none":
        return task
    size = math.prod(get_spec(config.env.id).observation_shape)
    stats = state.observation_stats or ObservationStats.empty(size)
    sample = config.policy.observation_sample_prob if task.phase == Phase.EVALUATE else 0.0
    return task.model_copy(update={"observation_norm": stats.normaliser(),
                                   "observation_sample_prob": sample})


def observations_sampled(result: EvaluationResult) -> dict[str, Any]:
    """State fields after a training phase: what it sampled waits for the next generation."""
    return {"observation_pending": result.observation_stats}


def observations_carried(state: PhaseState) -> dict[str, Any]:
    """State fields of the next generation: the samples of this one joined to the rest."""
    return {"observation_stats": ObservationStats.total([state.observation_stats,
                                                         state.observation_pending]),
            "observation_pending": None}


class AlgorithmState(Protocol):
    generation: int
    phase: Phase

    @property
    def done(self) -> bool: ...

    def model_dump(self, *, mode: str = ...) -> dict[str, Any]: ...


class Algorithm(Protocol):
    """An algorithm of the registry (``registry.py``), built for one run configuration."""

    config: RunConfig
    encoding: Encoding

    def init(self) -> AlgorithmState: ...

    def load_state(self, data: dict[str, Any]) -> AlgorithmState:
        """A state saved with ``model_dump(mode="json")``, read back."""
        ...

    def ask(self, state: AlgorithmState) -> EvaluationTask: ...

    def tell(self, state: AlgorithmState, task: EvaluationTask, result: EvaluationResult
             ) -> tuple[AlgorithmState, GenerationReport | TestReport | None]: ...

    def validation_seeds(self, generation: int) -> list[int]: ...

    def test_seeds(self) -> list[int]: ...
