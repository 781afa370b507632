import itertools

import pytest
import torch

from tests.factories import make_config
from worker.evolution import loop
from worker.evolution.algorithms import build_algorithm
from worker.evolution.ask_tell import Phase
from worker.evolution.evaluation import Evaluator
from worker.evolution.exceptions import AlgorithmStateError
from worker.evolution.genome import Genome
from worker.evolution.population import PopulationState
from worker.evolution.reports import GenerationReport


def _reports(config, **kwargs) -> list[GenerationReport]:
    return list(loop.run(config, **kwargs))


def test_same_config_and_seed_give_identical_runs():
    config = make_config(seed=11)
    first, second = _reports(config), _reports(config)
    assert [r.fitness for r in first] == [r.fitness for r in second]
    assert [r.elite for r in first] == [r.elite for r in second]
    assert [r.elite_validation_returns for r in first] == [
        r.elite_validation_returns for r in second]


def test_different_seeds_give_different_runs():
    assert _reports(make_config(seed=1))[0].fitness != _reports(make_config(seed=2))[0].fitness


def test_chunk_size_does_not_change_results():
    whole = _reports(make_config(seed=4, chunk_size=16, validation_chunk_size=16))
    chunked = _reports(make_config(seed=4, chunk_size=3, validation_chunk_size=1))
    assert [r.model_dump(exclude=_TIMINGS) for r in whole] == [
        r.model_dump(exclude=_TIMINGS) for r in chunked]


_TIMINGS = {"evaluation_wall_s", "validation_wall_s", "decode_wall_s"}


def test_generation_zero_is_fresh_and_later_ones_carry_the_elite_unmutated():
    config = make_config(seed=5, max_generations=3)
    algorithm = build_algorithm(config)
    state = algorithm.init()
    assert len(state.population) == 16 and all(len(g) == 0 for g in state.population)
    assert len({g.init_seed for g in state.population}) == 16
    evaluator = Evaluator(config)
    for _ in range(2):
        task = algorithm.ask(state)
        state, _ = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
        task = algorithm.ask(state)
        state, report = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
        assert state.population[0] == Genome.from_dict(report.elite)
        children = state.population[1:]
        assert all(len(c) == len(c.parent) + 1 for c in children)
        assert {c.mutations[-1].sigma for c in children} == {config.sigma}


def test_children_descend_from_the_top_t_of_the_previous_generation():
    config = make_config(seed=6, population_size=20, truncation=3, max_generations=2)
    algorithm, evaluator = build_algorithm(config), Evaluator(config)
    state = algorithm.init()
    task = algorithm.ask(state)
    state, _ = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
    top = {state.population[i] for i in sorted(range(20), key=lambda i: -state.fitness[i])[:3]}
    task = algorithm.ask(state)
    state, _ = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
    assert {c.parent for c in state.population[1:]} <= top


def test_elite_is_the_best_validation_mean_among_top_c_and_previous_elite():
    reports = _reports(make_config(seed=7, max_generations=3))
    for report in reports:
        best = max(c.validation_mean for c in report.candidates)
        assert report.elite_validation_mean == best
        assert len(report.candidates) in (4, 5)  # top C, plus the previous elite if not in it
    assert reports[1].candidates[-1].index == 0 or any(
        c.index == 0 for c in reports[1].candidates)


def test_validation_frames_count_in_the_budget_and_stop_the_run():
    reports = _reports(make_config(seed=8, max_generations=50, max_frames=6000))
    total = 0
    for r in reports:
        assert r.frames_validation > 0
        total += r.frames_evaluation + r.frames_validation
        assert r.frames_total == total and r.frames_generation == r.frames_evaluation + \
            r.frames_validation
    assert reports[-1].done and reports[-1].frames_total >= 6000
    assert all(r.frames_total < 6000 for r in reports[:-1])


def test_report_summarises_the_fitness_of_every_individual():
    report = _reports(make_config(seed=9, max_generations=1))[0]
    assert len(report.fitness) == 16
    assert report.summary.max == max(report.fitness)
    assert report.summary.min == min(report.fitness)
    assert report.summary.q25 <= report.summary.median <= report.summary.q75
    assert report.policy_params == report.genome_size == 4610
    assert report.done


def test_state_round_trips_through_json_and_resumes_identically():
    config = make_config(seed=10, max_generations=4)
    reference = _reports(config)
    saved: list[str] = []
    algorithm = build_algorithm(config)
    evaluator = Evaluator(config)
    state = algorithm.init()
    resumed_reports = []
    while not state.done:
        task = algorithm.ask(state)
        state, report = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
        if report is not None:
            resumed_reports.append(loop.with_diagnostics(evaluator, report))
        saved.append(state.model_dump_json())
        state = PopulationState.model_validate_json(saved[-1])  # as if the process restarted here
    assert [r.model_dump(exclude=_TIMINGS) for r in resumed_reports] == [
        r.model_dump(exclude=_TIMINGS) for r in reference]


def test_tell_refuses_results_that_do_not_answer_the_pending_ask():
    config = make_config()
    algorithm, evaluator = build_algorithm(config), Evaluator(config)
    state = algorithm.init()
    task = algorithm.ask(state)
    result = evaluator.evaluate(task.genomes, task.seeds)
    state, _ = algorithm.tell(state, task, result)
    assert state.phase == Phase.VALIDATE
    with pytest.raises(AlgorithmStateError):
        algorithm.tell(state, task, result)


def test_live_parameters_equal_parameters_decoded_from_the_elite_seed_list():
    config = make_config(seed=12, max_generations=4)
    live = Evaluator(config)
    reports = _reports(config, evaluator=live)
    fresh = Evaluator(config, cache_bytes=0)
    for report in reports:
        genome = Genome.from_dict(report.elite)
        assert torch.equal(live.decoder.decode(genome), fresh.decoder.decode(genome))


def test_random_search_draws_fresh_genomes_and_keeps_the_best_ever_elite():
    config = make_config(algorithm="rs", seed=13, max_generations=4)
    algorithm, evaluator = build_algorithm(config), Evaluator(config)
    state = algorithm.init()
    reports = []
    seen_init_seeds = set()
    while not state.done:
        if state.phase == Phase.EVALUATE:
            assert all(len(g) == 0 for g in state.population)
            seeds = {g.init_seed for g in state.population}
            assert not seeds & seen_init_seeds
            seen_init_seeds |= seeds
        task = algorithm.ask(state)
        state, report = algorithm.tell(state, task, evaluator.evaluate(task.genomes, task.seeds))
        if report is not None:
            reports.append(report)
    assert len(reports) == 4
    for previous, report in itertools.pairwise(reports):
        assert report.candidates[-1].index == -1  # the previous elite is re-validated
        if report.elite_index == -1:
            assert report.elite == previous.elite
    assert all(Genome.from_dict(r.elite).mutations == () for r in reports)


def test_test_phase_scores_the_final_elite_apart_from_the_budget():
    reports = _reports(make_config(seed=14, max_generations=2, test_episodes=7))
    *generations, test = reports
    assert test.kind == "test" and len(test.test_returns) == 7
    assert test.elite == generations[-1].elite
    assert generations[-1].frames_total == sum(r.frames_generation for r in generations)


def test_the_final_test_fans_out_in_jobs_of_test_chunk_episodes_and_reports_the_same():
    config = make_config(seed=14, max_generations=1, test_episodes=7, test_chunk_episodes=3)
    one_job = config.with_overrides({"test_chunk_episodes": None})
    fanned, whole = _reports(config)[-1], _reports(one_job)[-1]
    assert fanned.model_dump(exclude={"wall_s"}) == whole.model_dump(exclude={"wall_s"})
    assert len(fanned.test_seeds) == 7 and fanned.test_seeds == build_algorithm(config).test_seeds()
    algorithm = build_algorithm(config)
    state = algorithm.init().model_copy(update={"phase": Phase.TEST,
                                                "elite": Genome(3).mutate(4, 0.1, "theta")})
    jobs = algorithm.ask(state).chunks(config.chunk_size_for("test"))
    assert [len(job.seeds[0]) for job in jobs] == [3, 3, 1]
    old = build_algorithm(one_job).ask(state).chunks(one_job.chunk_size_for("test"))
    assert len(old) == 1 and old[0].seeds[0] == fanned.test_seeds


def test_a_config_stored_before_test_chunk_episodes_existed_tests_in_one_job():
    from worker.evolution.config import RunConfig

    stored = make_config(test_episodes=5).model_dump(mode="json")
    del stored["test_chunk_episodes"]
    assert RunConfig.from_stored(stored).test_chunk_episodes is None
    assert RunConfig().test_chunk_episodes == 25  # new runs fan out


@pytest.mark.parametrize("size", [1, 3, 8, 40])
def test_a_chunk_cut_alone_is_the_chunk_the_whole_cut_gives(size):
    """A chunk job cuts its own piece (``EvaluationTask.chunk``), not the whole task: the
    piece must be the same, and a chunk past the last is an error, not an empty task."""
    from worker.evolution.algorithms import build_algorithm

    algorithm = build_algorithm(make_config(population_size=10))
    task = algorithm.ask(algorithm.init())
    pieces = task.chunks(size)
    assert task.n_chunks(size) == len(pieces) == -(-10 // size)
    assert [task.chunk(k, size) for k in range(len(pieces))] == pieces
    assert list(itertools.chain.from_iterable(p.genomes for p in pieces)) == task.genomes
    with pytest.raises(IndexError):
        task.chunk(len(pieces), size)
