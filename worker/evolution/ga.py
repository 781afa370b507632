"""The Deep GA of Such et al. (2017) and the random-search baseline, as ask/tell algorithms.

The algorithm owns no environment and does no I/O. The caller loops::

    state = algorithm.init()
    while not state.done:
        task = algorithm.ask(state)          # genomes and the episode seeds to run them on
        result = evaluate(task)              # anywhere: in-process, or fanned out over RQ
        state, report = algorithm.tell(state, task, result)

Per generation g the state goes through two phases:

1. ``evaluate``: the population is scored on ``episodes_per_individual`` episodes each.
2. ``validate``: the top C by training fitness plus the previous elite are re-evaluated on E
   episodes (the same E seeds for all, so they are compared on equal terms); the best mean is
   the elite, and those frames count in the budget. ``tell`` returns the generation's report
   and builds generation g+1: the elite unchanged plus N-1 children, each of a parent drawn
   uniformly from the top T with one mutation appended (GA), or N fresh genomes (RS).

After the last generation an optional ``test`` phase scores the final elite apart from the
training curve. The state is a pydantic model: persist it between any two calls and resume.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, PlainSerializer, PlainValidator

from . import seeding
from .config import RunConfig
from .encoding import Encoding, build_encoding
from .evaluation import EvaluationResult
from .exceptions import AlgorithmStateError
from .genome import Genome
from .reports import CandidateScore, FitnessSummary, GenerationReport, TestReport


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

    def chunks(self, size: int) -> list[EvaluationTask]:
        """The task cut into pieces of at most ``size`` genomes (results concatenate back)."""
        return [
            EvaluationTask(phase=self.phase, generation=self.generation,
                           genomes=self.genomes[i:i + size], seeds=self.seeds[i:i + size])
            for i in range(0, len(self.genomes), size)
        ]


class GAState(BaseModel):
    """Everything the algorithm needs between two calls; JSON-serialisable."""

    generation: int = 0
    phase: Phase = Phase.EVALUATE
    population: list[GenomeField]
    fitness: list[float] | None = None
    candidates: list[int] | None = None  # population indices, validation order
    elite: GenomeField | None = None
    elite_in_population: int = -1  # index of the previous elite in this population, or -1
    frames_total: int = 0
    frames_evaluation: int = 0  # this generation's evaluation frames, until it is reported
    evaluation_wall_s: float = 0.0
    decode_wall_s: float = 0.0
    elite_validation_mean: float | None = None

    @property
    def done(self) -> bool:
        return self.phase == Phase.DONE


class DeepGA:
    """Deep GA (``algorithm='ga'``) or random search (``'rs'``) for one run configuration."""

    def __init__(self, config: RunConfig, encoding: Encoding | None = None) -> None:
        self.config = config
        self.encoding = encoding or build_encoding(config)
        self.mutation_target = next(iter(self.encoding.targets))

    # -- the population -----------------------------------------------------------------

    def _fresh(self, generation: int, index: int) -> Genome:
        return Genome(seeding.derive_seed(self.config.seed, seeding.PURPOSE_INIT,
                                          generation, index))

    def _mutation_target(self, generation: int, index: int) -> str:
        if self.config.encoding != "hyper":
            return self.mutation_target
        from .hyper import TARGET_H, TARGET_Z

        touches_z = seeding.bernoulli(self.config.seed, seeding.PURPOSE_HYPER_TARGET,
                                      self.config.hyper.z_mutation_prob, generation, index)
        return TARGET_Z if touches_z else TARGET_H

    def _mutation_sigma(self, target: str) -> float:
        hyper = self.config.hyper
        if self.config.encoding == "hyper":
            specific = hyper.sigma_z if target == "z" else hyper.sigma_h
            if specific is not None:
                return specific
        return self.config.sigma

    def _child(self, parents: list[Genome], generation: int, index: int) -> Genome:
        seed = self.config.seed
        parent = parents[seeding.uniform_index(seed, seeding.PURPOSE_PARENT, len(parents),
                                               generation, index)]
        target = self._mutation_target(generation, index)
        return parent.mutate(seeding.derive_seed(seed, seeding.PURPOSE_MUTATION, generation,
                                                 index), self._mutation_sigma(target), target)

    def init(self) -> GAState:
        return GAState(population=[self._fresh(0, i) for i in range(self.config.population_size)])

    def _next_population(self, state: GAState, elite: Genome) -> tuple[list[Genome], int]:
        g, n = state.generation + 1, self.config.population_size
        if self.config.algorithm == "rs":
            return [self._fresh(g, i) for i in range(n)], -1
        assert state.fitness is not None
        order = _rank(state.fitness)
        parents = [state.population[i] for i in order[: self.config.truncation]]
        return [elite, *(self._child(parents, g, i) for i in range(1, n))], 0

    # -- ask / tell ---------------------------------------------------------------------

    def ask(self, state: GAState) -> EvaluationTask:
        c, g = self.config, state.generation
        if state.phase == Phase.EVALUATE:
            seeds = [[seeding.env_seed(c.seed, seeding.PURPOSE_TRAIN_EPISODE, g, i, e)
                      for e in range(c.episodes_per_individual)]
                     for i in range(len(state.population))]
            return EvaluationTask(phase=state.phase, generation=g, genomes=state.population,
                                  seeds=seeds)
        if state.phase == Phase.VALIDATE:
            genomes = self._candidate_genomes(state)
            row = self.validation_seeds(g)
            return EvaluationTask(phase=state.phase, generation=g, genomes=genomes,
                                  seeds=[row] * len(genomes))
        if state.phase == Phase.TEST:
            assert state.elite is not None
            return EvaluationTask(phase=state.phase, generation=g, genomes=[state.elite],
                                  seeds=[self.test_seeds()])
        raise AlgorithmStateError("ask: the run is done")

    def validation_seeds(self, generation: int) -> list[int]:
        return [seeding.env_seed(self.config.seed, seeding.PURPOSE_VALIDATION_EPISODE,
                                 generation, e) for e in range(self.config.validation_split[1])]

    def test_seeds(self) -> list[int]:
        return [seeding.env_seed(self.config.seed, seeding.PURPOSE_TEST_EPISODE, e)
                for e in range(self.config.test_episodes)]

    def _candidate_genomes(self, state: GAState) -> list[Genome]:
        assert state.candidates is not None
        genomes = [state.population[i] for i in state.candidates]
        if state.elite is not None and state.elite_in_population < 0:
            genomes.append(state.elite)  # RS: the previous elite is not in the population
        return genomes

    def tell(self, state: GAState, task: EvaluationTask, result: EvaluationResult
             ) -> tuple[GAState, GenerationReport | TestReport | None]:
        if task.phase != state.phase or task.generation != state.generation:
            raise AlgorithmStateError(
                f"tell: results of {task.phase}/{task.generation} do not answer the pending "
                f"{state.phase}/{state.generation}")
        if len(result.returns) != len(task.genomes):
            raise AlgorithmStateError("tell: one list of returns per genome is expected")
        if state.phase == Phase.EVALUATE:
            return self._tell_evaluation(state, result), None
        if state.phase == Phase.VALIDATE:
            return self._tell_validation(state, task, result)
        return self._tell_test(state, task, result)

    def _tell_evaluation(self, state: GAState, result: EvaluationResult) -> GAState:
        fitness = result.means
        top = _rank(fitness)[: self.config.validation_split[0]]
        candidates = list(top)
        if state.elite_in_population >= 0 and state.elite_in_population not in candidates:
            candidates.append(state.elite_in_population)
        return state.model_copy(update={
            "phase": Phase.VALIDATE, "fitness": fitness, "candidates": candidates,
            "frames_total": state.frames_total + result.frames,
            "frames_evaluation": result.frames, "evaluation_wall_s": result.wall_s,
            "decode_wall_s": result.decode_s,
        })

    def _tell_validation(self, state: GAState, task: EvaluationTask, result: EvaluationResult
                         ) -> tuple[GAState, GenerationReport]:
        c = self.config
        assert state.fitness is not None and state.candidates is not None
        means = result.means
        best = int(np.argmax(means))  # ties: the first, i.e. the better training fitness
        elite = task.genomes[best]
        indices = [*state.candidates, -1][: len(task.genomes)]
        elite_index = indices[best]
        frames_total = state.frames_total + result.frames
        last = state.generation + 1 >= c.max_generations or (
            c.max_frames is not None and frames_total >= c.max_frames)
        report = GenerationReport(
            generation=state.generation, algorithm=c.algorithm, encoding=c.encoding,
            population_size=len(state.population), fitness=state.fitness,
            summary=FitnessSummary.of(state.fitness), elite=elite.to_dict(),
            elite_index=elite_index, elite_validation_mean=means[best],
            elite_validation_std=float(np.std(result.returns[best])),
            elite_validation_returns=result.returns[best], validation_seeds=task.seeds[best],
            candidates=[CandidateScore(index=i, training_fitness=state.fitness[i] if i >= 0
                                       else None, validation_mean=m,
                                       validation_std=float(np.std(r)))
                        for i, m, r in zip(indices, means, result.returns, strict=True)],
            frames_evaluation=state.frames_evaluation, frames_validation=result.frames,
            frames_generation=state.frames_evaluation + result.frames, frames_total=frames_total,
            episodes_generation=sum(len(s) for s in task.seeds)
            + len(state.population) * c.episodes_per_individual,
            evaluation_wall_s=state.evaluation_wall_s, validation_wall_s=result.wall_s,
            decode_wall_s=state.decode_wall_s + result.decode_s,
            genome_size=self.encoding.genome_size,
            policy_params=self.encoding.architecture.num_params, done=last,
        )
        common = {"elite": elite, "frames_total": frames_total,
                  "elite_validation_mean": means[best], "frames_evaluation": 0,
                  "evaluation_wall_s": 0.0, "decode_wall_s": 0.0}
        if last:
            phase = Phase.TEST if c.test_episodes > 0 else Phase.DONE
            return state.model_copy(update={"phase": phase, **common}), report
        population, elite_at = self._next_population(state, elite)
        new_state = GAState(generation=state.generation + 1, phase=Phase.EVALUATE,
                            population=population, elite_in_population=elite_at, **common)
        return new_state, report

    def _tell_test(self, state: GAState, task: EvaluationTask, result: EvaluationResult
                   ) -> tuple[GAState, TestReport]:
        assert state.elite is not None
        returns = result.returns[0]
        report = TestReport(generation=state.generation, elite=state.elite.to_dict(),
                            test_mean=float(np.mean(returns)), test_std=float(np.std(returns)),
                            test_returns=returns, test_seeds=task.seeds[0],
                            frames_test=result.frames, wall_s=result.wall_s)
        return state.model_copy(update={"phase": Phase.DONE}), report


def _rank(fitness: list[float]) -> list[int]:
    """Indices from best to worst; ties keep the lower index first (a stable sort)."""
    return sorted(range(len(fitness)), key=lambda i: -fitness[i])
