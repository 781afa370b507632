"""OpenAI-ES (``'es'``): Salimans, Ho, Chen, Sidor & Sutskever (2017), "Evolution Strategies as
a Scalable Alternative to Reinforcement Learning", after openai/evolution-strategies-starter
(es.py, optimizers.py) and the ES of uber-research/deep-neuroevolution.

One mean vector θ (the genome vector: the policy's weights under DNE, H and z under HNE, which
makes it Hyper-ES). Per generation g:

1. ``evaluate``: N/2 mirrored pairs θ ± σ ε_j, each ε_j named by a seed exactly as a GA
   mutation is (one seed per part of the genome), so a perturbation is a genome document:
   the mean's digest (``base``) and its seeds. Both members of a pair play the same episodes.
2. ``validate``: θ itself on E episodes, the ES "elite", counted in the frame budget like the
   GA's validation. Then the update: centred ranks of the N fitnesses in [-0.5, 0.5], the pair
   weights w_j = u(θ + σε_j) - u(θ - σε_j), the estimate ĝ = Σ_j w_j ε_j / N, and Adam on
   -ĝ + weight_decay · θ (σ folded into the step size, as OpenAI's code does).

The mean and Adam's moments are dense, so the state names them by content digest and keeps
them in a ``Checkpoints`` store. Every operation on them is a separately rounded float32
elementwise step in a fixed order: the same fitnesses give the same bits on any machine.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from . import episode_seeds, seeding
from .ask_tell import (
    EvaluationTask,
    Phase,
    PhaseState,
    observations_carried,
    observations_sampled,
    with_observations,
)
from .checkpoints import Checkpoints, MemoryCheckpoints
from .config import RunConfig
from .encoding import Encoding, build_encoding
from .evaluation import EvaluationResult
from .exceptions import AlgorithmStateError
from .genome import Genome
from .mutation_scale import target_sigmas
from .population import check_answer, is_last, test_report, test_seeds, test_task
from .population import validation_seeds as shared_validation_seeds
from .reports import CandidateScore, FitnessSummary, GenerationReport, TestReport


class ESState(PhaseState):
    """Between two calls; JSON-serialisable, with the dense parts named by digest. Its elite
    is the last validated mean (what the test phase plays)."""

    mean: str  # θ of this generation
    adam_m: str | None = None  # Adam's moments (None: still zero)
    adam_v: str | None = None
    adam_step: int = 0


def centred_ranks(fitness: list[float]) -> np.ndarray:
    """Ranks scaled to [-0.5, 0.5], the worst -0.5 (OpenAI's ``compute_centered_ranks``);
    ties are ranked by position (a stable sort), so they never depend on the sort's order."""
    x = np.asarray(fitness, dtype=np.float64)
    ranks = np.empty(len(x), dtype=np.float64)
    ranks[np.argsort(x, kind="stable")] = np.arange(len(x), dtype=np.float64)
    return ranks / (len(x) - 1) - 0.5


class OpenAIES:
    """Mirrored sampling, centred-rank shaping, Adam with L2 weight decay."""

    def __init__(self, config: RunConfig, encoding: Encoding | None = None,
                 checkpoints: Checkpoints | None = None) -> None:
        self.config = config
        self.encoding = encoding or build_encoding(config)
        self.checkpoints = checkpoints if checkpoints is not None else MemoryCheckpoints()
        self.init_seed = seeding.derive_seed(config.seed, seeding.PURPOSE_INIT, 0, 0)
        self._generator = torch.Generator(device="cpu")

    # -- the mean and its perturbations ---------------------------------------------------

    def init(self) -> ESState:
        mean = self.encoding.init_vector(self._generator.manual_seed(self.init_seed))
        return ESState(mean=self.checkpoints.put(mean))

    def load_state(self, data: dict[str, Any]) -> ESState:
        return ESState.model_validate(data)

    def mean_genome(self, state: ESState) -> Genome:
        return Genome(self.init_seed, (), state.mean)

    def _noise_seed(self, generation: int, pair: int, part: int) -> int:
        return seeding.derive_seed(self.config.seed, seeding.PURPOSE_ES_NOISE, generation, pair,
                                   part)

    def perturbation(self, state: ESState, pair: int, sign: int) -> Genome:
        """θ + sign · σ ε_pair: one mutation per part of the genome, of the pair's seeds."""
        genome, sigmas = self.mean_genome(state), self.part_sigmas()
        for part, target in enumerate(self.encoding.targets):
            genome = genome.mutate(self._noise_seed(state.generation, pair, part),
                                   sign * sigmas[target], target)
        return genome

    def part_sigmas(self) -> dict[str, float]:
        """The noise's sigma per part: es.sigma, or under HNE with ``mutation_scale 'policy'``
        each part's measured in the policy's terms from the run's initial mean
        (``mutation_scale.py``). Adam's step is invariant to a part's noise scale, so the
        update reads unit noise either way."""
        return target_sigmas(self.config, self.encoding, self.init_seed)

    # -- ask / tell ---------------------------------------------------------------------

    def ask(self, state: ESState) -> EvaluationTask:
        return with_observations(self.config, state, self._ask(state))

    def _ask(self, state: ESState) -> EvaluationTask:
        c, g = self.config, state.generation
        if state.phase == Phase.EVALUATE:
            genomes, seeds = [], []
            for pair, row in enumerate(episode_seeds.training_rows(c, g)):
                genomes += [self.perturbation(state, pair, +1), self.perturbation(state, pair, -1)]
                seeds += [row, row]
            return EvaluationTask(phase=state.phase, generation=g, genomes=genomes, seeds=seeds)
        if state.phase == Phase.VALIDATE:
            return EvaluationTask(phase=state.phase, generation=g,
                                  genomes=[self.mean_genome(state)],
                                  seeds=[self.validation_seeds(g)])
        if state.phase == Phase.TEST:
            assert state.elite is not None
            return test_task(c, g, state.elite, self.test_seeds())
        raise AlgorithmStateError("ask: the run is done")

    def validation_seeds(self, generation: int) -> list[int]:
        return shared_validation_seeds(self.config, generation)

    def test_seeds(self) -> list[int]:
        return test_seeds(self.config)

    def tell(self, state: ESState, task: EvaluationTask, result: EvaluationResult
             ) -> tuple[ESState, GenerationReport | TestReport | None]:
        check_answer(state, task, result)
        if state.phase == Phase.EVALUATE:
            return state.model_copy(update={
                "phase": Phase.VALIDATE, "fitness": result.means,
                "frames_total": state.frames_total + result.frames,
                "frames_evaluation": result.frames, "evaluation_wall_s": result.wall_s,
                "decode_wall_s": result.decode_s, **observations_sampled(result)}), None
        if state.phase == Phase.VALIDATE:
            return self._tell_validation(state, task, result)
        report = test_report(state.generation, task, result)
        return state.model_copy(update={"phase": Phase.DONE}), report

    def _tell_validation(self, state: ESState, task: EvaluationTask, result: EvaluationResult
                         ) -> tuple[ESState, GenerationReport]:
        c = self.config
        assert state.fitness is not None
        returns, mean_score = result.returns[0], result.means[0]
        frames_total = state.frames_total + result.frames
        last = is_last(c, state.generation, frames_total)
        elite = self.mean_genome(state)
        common = {"elite": elite, "frames_total": frames_total,
                  "elite_validation_mean": mean_score, "frames_evaluation": 0,
                  "evaluation_wall_s": 0.0, "decode_wall_s": 0.0}
        if last:  # the last mean is the run's elite: no update after it
            stats, new_state = {}, state.model_copy(update={
                "phase": Phase.TEST if c.test_episodes > 0 else Phase.DONE, **common})
        else:
            stats, moved = self.update(state)
            new_state = ESState(generation=state.generation + 1, **moved, **common,
                                **observations_carried(state))
        report = GenerationReport(
            generation=state.generation, algorithm=c.algorithm, encoding=c.encoding,
            population_size=len(state.fitness), fitness=state.fitness,
            summary=FitnessSummary.of(state.fitness), elite=elite.to_dict(), elite_index=-1,
            elite_validation_mean=mean_score, elite_validation_std=float(np.std(returns)),
            elite_validation_returns=returns, validation_seeds=task.seeds[0],
            candidates=[CandidateScore(index=-1, training_fitness=None,
                                       validation_mean=mean_score,
                                       validation_std=float(np.std(returns)))],
            frames_evaluation=state.frames_evaluation, frames_validation=result.frames,
            frames_generation=state.frames_evaluation + result.frames, frames_total=frames_total,
            episodes_generation=len(returns) + len(state.fitness) * c.episodes_per_individual,
            evaluation_wall_s=state.evaluation_wall_s, validation_wall_s=result.wall_s,
            decode_wall_s=state.decode_wall_s + result.decode_s,
            genome_size=self.encoding.genome_size,
            policy_params=self.encoding.architecture.num_params, done=last,
            algorithm_stats=stats, observation_norm=task.observation_norm)
        return new_state, report

    # -- the update ---------------------------------------------------------------------

    def gradient(self, state: ESState) -> torch.Tensor:
        """ĝ = Σ_j (u⁺_j - u⁻_j) ε_j / N over the centred ranks u, in pair order."""
        assert state.fitness is not None
        u = centred_ranks(state.fitness)
        n = len(state.fitness)
        gradient = torch.zeros(self.encoding.genome_size, dtype=torch.float32)
        for pair in range(n // 2):
            weight = np.float32((u[2 * pair] - u[2 * pair + 1]) / n)
            if weight == 0:
                continue
            for part, target in enumerate(self.encoding.targets.values()):
                noise = torch.randn(target.stop - target.start, dtype=torch.float32,
                                    generator=self._generator.manual_seed(
                                        self._noise_seed(state.generation, pair, part)))
                gradient[target].add_(noise.mul_(float(weight)))
        return gradient

    def update(self, state: ESState) -> tuple[dict[str, float], dict[str, Any]]:
        """Adam on -ĝ + weight_decay θ (OpenAI's ``Adam._compute_step``): the new mean and
        moments, and the update's statistics."""
        es = self.config.es
        theta = self.checkpoints.get(state.mean)
        zeros = torch.zeros_like(theta)
        m = self.checkpoints.get(state.adam_m) if state.adam_m else zeros
        v = self.checkpoints.get(state.adam_v) if state.adam_v else zeros
        estimate = self.gradient(state)
        g = theta.mul(es.weight_decay).sub_(estimate)
        t = state.adam_step + 1
        a = np.float32(es.learning_rate * np.sqrt(1 - es.beta2 ** t) / (1 - es.beta1 ** t))
        m = m.mul(es.beta1).add_(g.mul(1 - es.beta1))
        v = v.mul(es.beta2).add_(g.mul(g).mul_(1 - es.beta2))
        step = m.div(v.sqrt().add_(es.epsilon)).mul_(-float(a))
        new_theta = theta.add(step)
        theta_norm = float(torch.linalg.vector_norm(theta.double()))
        stats = {"grad_norm": float(torch.linalg.vector_norm(estimate.double())),
                 "update_ratio": float(torch.linalg.vector_norm(step.double())) / theta_norm
                 if theta_norm else 0.0,
                 "mean_norm": theta_norm}
        moved = {"mean": self.checkpoints.put(new_theta), "adam_m": self.checkpoints.put(m),
                 "adam_v": self.checkpoints.put(v), "adam_step": t}
        return stats, moved
