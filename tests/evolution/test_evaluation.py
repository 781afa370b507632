import pytest

from tests.factories import make_config, make_genome
from worker.evolution.evaluation import Evaluator
from worker.evolution.exceptions import DeviceUnavailableError

GENOMES = [make_genome(i, mutations=i % 3) for i in range(12)]
SEEDS = [[1000 + 10 * i + e for e in range(2)] for i in range(12)]


def test_evaluating_the_same_chunk_twice_gives_identical_returns():
    evaluator = Evaluator(make_config())
    first = evaluator.evaluate(GENOMES, SEEDS)
    second = evaluator.evaluate(GENOMES, SEEDS)
    assert first.returns == second.returns and first.frames == second.frames


def test_an_individual_evaluated_alone_scores_as_it_did_in_its_chunk():
    evaluator = Evaluator(make_config())
    together = evaluator.evaluate(GENOMES, SEEDS).returns
    alone = [evaluator.evaluate([g], [s]).returns[0] for g, s in zip(GENOMES, SEEDS, strict=True)]
    assert alone == together


@pytest.mark.parametrize("slots", [1, 3, 7, 24, 64])
def test_slot_count_changes_speed_never_results(slots):
    reference = Evaluator(make_config(eval_slots=5)).evaluate(GENOMES, SEEDS)
    result = Evaluator(make_config(eval_slots=slots)).evaluate(GENOMES, SEEDS)
    assert result.returns == reference.returns and result.steps == reference.steps


def test_vectorised_and_per_env_pools_score_identically():
    fast = Evaluator(make_config()).evaluate(GENOMES, SEEDS)
    plain = Evaluator(make_config(), vectorised_env=False).evaluate(GENOMES, SEEDS)
    assert fast.returns == plain.returns


def test_finished_episodes_are_masked_out_and_frames_counted_once():
    result = Evaluator(make_config()).evaluate(GENOMES, SEEDS)
    lengths = [n for row in result.lengths for n in row]
    assert min(lengths) < max(lengths)  # episodes of different lengths ran side by side
    assert result.steps == result.frames == sum(lengths)
    # CartPole pays 1 per step: the return of each episode is exactly its length.
    assert [r for row in result.returns for r in row] == [float(n) for n in lengths]


def test_different_env_seeds_give_different_starts():
    evaluator = Evaluator(make_config())
    genome = [make_genome(4)]
    returns = {evaluator.evaluate(genome, [[s]]).returns[0][0] for s in range(20)}
    assert len(returns) > 1


def test_decoding_cache_does_not_change_returns():
    cached = Evaluator(make_config()).evaluate(GENOMES, SEEDS)
    uncached = Evaluator(make_config(), cache_bytes=0).evaluate(GENOMES, SEEDS)
    assert cached.returns == uncached.returns


def test_continuous_and_box2d_environments_evaluate():
    for env_id in ("Pendulum-v1", "LunarLanderContinuous-v3", "Acrobot-v1"):
        config = make_config(env={"id": env_id, "max_episode_frames": 60})
        result = Evaluator(config).evaluate(GENOMES[:3], [[1], [2], [3]])
        assert result.frames <= 3 * 60 and all(len(r) == 1 for r in result.returns)


def test_cuda_device_without_a_gpu_is_a_clear_error():
    import torch

    if torch.cuda.is_available():
        result = Evaluator(make_config(device="cuda")).evaluate(GENOMES[:2], SEEDS[:2])
        assert len(result.returns) == 2
    else:
        with pytest.raises(DeviceUnavailableError, match="cuda"):
            Evaluator(make_config(device="cuda"))


def test_should_stop_interrupts_a_running_evaluation_and_no_answer_changes_nothing(
        monkeypatch):
    from worker.evolution import evaluation
    from worker.evolution.exceptions import EvaluationInterrupted

    monkeypatch.setattr(evaluation, "STOP_CHECK_S", 0.0)  # ask at every step
    evaluator = Evaluator(make_config(eval_slots=3))
    asked = []
    reference = evaluator.evaluate(GENOMES, SEEDS)
    kept = evaluator.evaluate(GENOMES, SEEDS, should_stop=lambda: bool(asked.append(1)))
    assert kept.returns == reference.returns and len(asked) > 10
    with pytest.raises(EvaluationInterrupted):
        evaluator.evaluate(GENOMES, SEEDS, should_stop=lambda: True)
