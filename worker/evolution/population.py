"""The phases the Deep GA and random search share: a population of seed-list genomes,
scored, its best re-validated, the elite kept, and the final elite tested.

Per generation g the state goes through two phases:

1. ``evaluate``: the population is scored on ``episodes_per_individual`` episodes each.
2. ``validate``: the top C by training fitness plus the previous elite are re-evaluated on E
   episodes (the same E seeds for all, so they are compared on equal terms); the best mean is
   the elite, and those frames count in the budget. ``tell`` returns the generation's report
   and asks the algorithm (``next_population``) for generation g+1.

After the last generation an optional ``test`` phase scores the final elite apart from the
training curve. What an algorithm adds is how generation g+1 is made: ``ga.py`` (children of
the top T, the elite kept) and ``random_search.py`` (N fresh genomes).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import episode_seeds
from .ask_tell import (
    EvaluationTask,
    GenomeField,
    Phase,
    PhaseState,
    observations_carried,
    observations_sampled,
    with_observations,
)
from .config import RunConfig
from .encoding import Encoding, build_encoding
from .evaluation import EvaluationResult
from .exceptions import AlgorithmStateError
from .genome import Genome, shared_lineages
from .reports import CandidateScore, FitnessSummary, GenerationReport, TestReport
from .selection import init_seed, rank


class PopulationState(PhaseState):
    """Everything the algorithm needs between two calls; JSON-serialisable."""

    population: list[GenomeField]
    candidates: list[int] | None = None  # population indices, validation order
    elite_in_population: int = -1  # index of the previous elite in this population, or -1


class PopulationAlgorithm:
    """The shared phases; a subclass says how the next population is made."""

    def __init__(self, config: RunConfig, encoding: Encoding | None = None,
                 checkpoints: object | None = None) -> None:
        self.config = config  # (seed-list genomes only: ``checkpoints`` is not needed)
        self.encoding = encoding or build_encoding(config)

    def next_population(self, state: PopulationState, elite: Genome
                        ) -> tuple[list[Genome], int]:
        """Generation ``state.generation + 1`` and the index of ``elite`` in it (or -1)."""
        raise NotImplementedError

    def fresh(self, generation: int, index: int) -> Genome:
        return Genome(init_seed(self.config.seed, generation, index))

    def init(self) -> PopulationState:
        return PopulationState(
            population=[self.fresh(0, i) for i in range(self.config.population_size)])

    def load_state(self, data: dict[str, Any]) -> PopulationState:
        with shared_lineages():  # the population's lists share their parents' entries
            return PopulationState.model_validate(data)

    # -- ask / tell ---------------------------------------------------------------------

    def ask(self, state: PopulationState) -> EvaluationTask:
        return with_observations(self.config, state, self._ask(state))

    def _ask(self, state: PopulationState) -> EvaluationTask:
        c, g = self.config, state.generation
        if state.phase == Phase.EVALUATE:
            seeds = episode_seeds.training_rows(c, g)
            if len(seeds) != len(state.population):
                raise AlgorithmStateError(f"evaluate: a population of {len(state.population)}, "
                                          f"not the config's {c.population_size}")
            return EvaluationTask(phase=state.phase, generation=g, genomes=state.population,
                                  seeds=seeds)
        if state.phase == Phase.VALIDATE:
            genomes = self._candidate_genomes(state)
            row = self.validation_seeds(g)
            return EvaluationTask(phase=state.phase, generation=g, genomes=genomes,
                                  seeds=[row] * len(genomes))
        if state.phase == Phase.TEST:
            assert state.elite is not None
            return test_task(self.config, g, state.elite, self.test_seeds())
        raise AlgorithmStateError("ask: the run is done")

    def validation_seeds(self, generation: int) -> list[int]:
        return validation_seeds(self.config, generation)

    def test_seeds(self) -> list[int]:
        return test_seeds(self.config)

    def _candidate_genomes(self, state: PopulationState) -> list[Genome]:
        assert state.candidates is not None
        genomes = [state.population[i] for i in state.candidates]
        if state.elite is not None and state.elite_in_population < 0:
            genomes.append(state.elite)  # RS: the previous elite is not in the population
        return genomes

    def tell(self, state: PopulationState, task: EvaluationTask, result: EvaluationResult
             ) -> tuple[PopulationState, GenerationReport | TestReport | None]:
        check_answer(state, task, result)
        if state.phase == Phase.EVALUATE:
            return self._tell_evaluation(state, result), None
        if state.phase == Phase.VALIDATE:
            return self._tell_validation(state, task, result)
        report = test_report(state.generation, task, result)
        return state.model_copy(update={"phase": Phase.DONE}), report

    def _tell_evaluation(self, state: PopulationState, result: EvaluationResult
                         ) -> PopulationState:
        fitness = result.means
        top = rank(fitness)[: self.config.validation_split[0]]
        candidates = list(top)
        if state.elite_in_population >= 0 and state.elite_in_population not in candidates:
            candidates.append(state.elite_in_population)
        return state.model_copy(update={
            "phase": Phase.VALIDATE, "fitness": fitness, "candidates": candidates,
            "frames_total": state.frames_total + result.frames,
            "frames_evaluation": result.frames, "evaluation_wall_s": result.wall_s,
            "decode_wall_s": result.decode_s, **observations_sampled(result),
        })

    def _tell_validation(self, state: PopulationState, task: EvaluationTask,
                         result: EvaluationResult) -> tuple[PopulationState, GenerationReport]:
        c = self.config
        assert state.fitness is not None and state.candidates is not None
        means = result.means
        best = int(np.argmax(means))  # ties: the first, i.e. the better training fitness
        elite = task.genomes[best]
        indices = [*state.candidates, -1][: len(task.genomes)]
        elite_index = indices[best]
        frames_total = state.frames_total + result.frames
        last = is_last(c, state.generation, frames_total)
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
            observation_norm=task.observation_norm,
        )
        common = {"elite": elite, "frames_total": frames_total,
                  "elite_validation_mean": means[best], "frames_evaluation": 0,
                  "evaluation_wall_s": 0.0, "decode_wall_s": 0.0}
        if last:
            phase = Phase.TEST if c.test_episodes > 0 else Phase.DONE
            return state.model_copy(update={"phase": phase, **common}), report
        population, elite_at = self.next_population(state, elite)
        new_state = PopulationState(generation=state.generation + 1, phase=Phase.EVALUATE,
                                    population=population, elite_in_population=elite_at,
                                    **common, **observations_carried(state))
        return new_state, report


# -- what any algorithm's phases can share ----------------------------------------------

validation_seeds = episode_seeds.validation_seeds
test_seeds = episode_seeds.final_test_seeds


def test_task(config: RunConfig, generation: int, elite: Genome, seeds: list[int]
              ) -> EvaluationTask:
    """The final elite's test episodes, cut into rows of ``test_chunk_episodes`` (one a job)."""
    per_row = config.test_chunk_episodes or config.test_episodes
    rows = [seeds[i:i + per_row] for i in range(0, len(seeds), per_row)]
    return EvaluationTask(phase=Phase.TEST, generation=generation, genomes=[elite] * len(rows),
                          seeds=rows)


def test_report(generation: int, task: EvaluationTask, result: EvaluationResult) -> TestReport:
    # The elite's episodes, in seed order, whichever rows (jobs) they were cut into.
    returns = [value for row in result.returns for value in row]
    return TestReport(generation=generation, elite=task.genomes[0].to_dict(),
                      test_mean=float(np.mean(returns)), test_std=float(np.std(returns)),
                      test_returns=returns, test_seeds=[s for row in task.seeds for s in row],
                      frames_test=result.frames, wall_s=result.wall_s)


def check_answer(state: Any, task: EvaluationTask, result: EvaluationResult) -> None:
    if task.phase != state.phase or task.generation != state.generation:
        raise AlgorithmStateError(
            f"tell: results of {task.phase}/{task.generation} do not answer the pending "
            f"{state.phase}/{state.generation}")
    if len(result.returns) != len(task.genomes):
        raise AlgorithmStateError("tell: one list of returns per genome is expected")


def is_last(config: RunConfig, generation: int, frames_total: int) -> bool:
    return generation + 1 >= config.max_generations or (
        config.max_frames is not None and frames_total >= config.max_frames)
