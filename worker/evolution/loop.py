"""The in-process loop: ask, evaluate chunk by chunk, tell; the caller stores the reports."""

from __future__ import annotations

from collections.abc import Callable, Iterator

from .algorithms import build_algorithm
from .ask_tell import AlgorithmState, EvaluationTask
from .checkpoints import Checkpoints, MemoryCheckpoints
from .config import RunConfig
from .evaluation import EvaluationProgress, EvaluationResult, Evaluator
from .genome import Genome
from .init_diagnostics import initial_policies
from .reports import GenerationReport, InitialPolicies, TestReport


def evaluate_task(evaluator: Evaluator, task: EvaluationTask, chunk_size: int,
                  on_progress: Callable[[EvaluationTask, EvaluationProgress], None] | None = None
                  ) -> EvaluationResult:
    """A task evaluated chunk by chunk, as the queue fans it out; ``on_progress`` hears how
    far the whole task is, every few tenths of a second."""
    parts, total = [], sum(len(row) for row in task.seeds)
    for part in task.chunks(chunk_size):
        done = EvaluationProgress(sum(len(r) for p in parts for r in p.returns),
                                  total - sum(len(row) for row in part.seeds),
                                  sum(p.frames for p in parts), sum(p.wall_s for p in parts))
        report = on_progress and (lambda now, done=done: on_progress(task, now.after(done)))
        parts.append(evaluator.evaluate(part.genomes, part.seeds, on_progress=report,
                                        observation_norm=part.observation_norm,
                                        observation_sample_prob=part.observation_sample_prob))
    return EvaluationResult.concat(parts)


def initial_state(evaluator: Evaluator, config: RunConfig,
                  checkpoints: Checkpoints | None = None
                  ) -> tuple[AlgorithmState, InitialPolicies]:
    """A run's generation-0 state and the probe of its policies, stored together by the
    queue's ``start_run``, ``hne evolve`` and the tests' factories. Probed before generation 0
    plays: on Atari a run shows what its policies do with their inputs minutes before its
    first generation is stored."""
    checkpoints = checkpoints if checkpoints is not None else MemoryCheckpoints()
    evaluator.decoder.checkpoints = checkpoints
    algorithm = build_algorithm(config, evaluator.encoding, checkpoints)
    state = algorithm.init()
    first = algorithm.ask(state)  # generation 0's population
    return state, initial_policies(evaluator, first.genomes, config.seed)


def run(config: RunConfig, evaluator: Evaluator | None = None,
        state: AlgorithmState | None = None,
        on_state: Callable[[AlgorithmState], None] | None = None,
        on_progress: Callable[[EvaluationTask, EvaluationProgress], None] | None = None,
        checkpoints: Checkpoints | None = None) -> Iterator[GenerationReport | TestReport]:
    """Evolve to the end (or from a saved ``state``), yielding each report as it is made;
    ``on_progress`` hears how far each phase is while it plays. ``checkpoints`` keeps an ES
    run's dense vectors (in memory unless given)."""
    evaluator = evaluator or Evaluator(config)
    checkpoints = checkpoints if checkpoints is not None else MemoryCheckpoints()
    evaluator.decoder.checkpoints = checkpoints
    algorithm = build_algorithm(config, evaluator.encoding, checkpoints)
    state = state or algorithm.init()
    while not state.done:
        task = algorithm.ask(state)
        result = evaluate_task(evaluator, task, config.chunk_size_for(task.phase), on_progress)
        state, report = algorithm.tell(state, task, result)
        if on_state is not None:
            on_state(state)
        if isinstance(report, GenerationReport):
            report = with_diagnostics(evaluator, report)
        if report is not None:
            yield report


def with_diagnostics(evaluator: Evaluator, report: GenerationReport) -> GenerationReport:
    """The report with the elite's weight statistics and layer scales filled in."""
    extra = evaluator.diagnostics(Genome.from_dict(report.elite),
                                  with_direct_init=report.generation == 0)
    return report.model_copy(update=extra)
