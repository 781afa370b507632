"""worker/evolution/ale_vector.py: Atari through ALE's C++ vector env (``env.backend``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from tests.factories import make_atari_config, make_config, make_genome
from worker.evolution.ale_vector import AlePool
from worker.evolution.config import RunConfig, config_errors
from worker.evolution.elite_file import load_elite
from worker.evolution.evaluation import Evaluator
from worker.evolution.policies import CONV_BLOCK
from worker.evolution.recording import record_episode
from worker.numerics import cpu_vendor

FIXTURES = Path(__file__).parents[1] / "fixtures" / "elites"


def _play(pool: AlePool, slot: int, seed: int, steps: int) -> tuple[np.ndarray, list[float]]:
    """An episode in ``slot``, with actions a function of the step only."""
    frames, rewards = [pool.start(slot, seed)], []
    for t in range(steps):
        obs, reward, done = pool.step(np.array([slot]), np.array([(7 * t + 3) % 18]))
        frames.append(obs[0])
        rewards.append(float(reward[0]))
        if done[0]:
            break
    return np.stack(frames), rewards


def test_a_seeded_partial_reset_plays_the_episode_of_a_fresh_env_whatever_the_slot_or_threads():
    config = make_atari_config(env={"sticky_actions": True}).env
    alone = AlePool(config, 1)
    wide = AlePool(config, 5, threads=2)
    try:
        _play(wide, 3, 99, 40)  # the slot has played another episode first
        for slot in (3, 0):
            for seed in (123, 7):
                frames, rewards = _play(wide, slot, seed, 150)
                fresh_frames, fresh_rewards = _play(alone, 0, seed, 150)
                assert np.array_equal(frames, fresh_frames) and rewards == fresh_rewards
    finally:
        alone.close()
        wide.close()


def test_the_pool_cuts_episodes_at_the_configured_frames():
    pool = AlePool(make_atari_config(env={"max_episode_frames": 400}).env, 2)
    try:
        _, rewards = _play(pool, 1, 5, 10_000)
        assert len(rewards) == 100  # 400 frames at frame-skip 4
    finally:
        pool.close()


GENOMES = [make_genome(i, mutations=1, sigma=0.005) for i in range(5)]
SEEDS = [[100 + i, 200 + i] for i in range(5)]  # 10 episodes: two lanes where 2 are given


@pytest.mark.parametrize(("slots", "lanes"), [(1, 2), (3, 2), (10, 2), (10, 1)])
def test_an_individual_scores_the_same_alone_as_in_any_chunk_slot_and_lane_count(slots, lanes):
    config = make_atari_config(eval_slots=slots, env={"max_episode_frames": 600})
    assert config.env.resolved_backend == "ale_vector" and config.numerics == "fp32"
    evaluator = Evaluator(config, lanes=lanes)
    together = evaluator.evaluate(GENOMES, SEEDS)
    alone = Evaluator(make_atari_config(eval_slots=1, env={"max_episode_frames": 600}))
    for i in (3, 1):
        assert alone.evaluate([GENOMES[i]], [SEEDS[i]]).returns[0] == together.returns[i]
    assert together.frames == 4 * sum(sum(lengths) for lengths in together.lengths)
    evaluator.close()
    alone.close()


def test_a_job_of_half_a_conv_block_runs_in_one_lane_and_a_bigger_one_in_two():
    """Issue 32: a job of a few episodes split in two lanes would pad two blocks."""
    evaluator = Evaluator(make_atari_config(eval_slots=16))
    assert evaluator.lane_sizes(CONV_BLOCK // 2) == [CONV_BLOCK // 2]
    assert evaluator.lane_sizes(3) == [3]
    assert evaluator.lane_sizes(CONV_BLOCK // 2 + 1) == [3, 2]
    legacy = Evaluator(make_atari_config(eval_slots=16, numerics="legacy"))
    assert legacy.lane_sizes(3) == [2, 1]  # its bits depend on the split: kept as it was


def test_a_replay_recording_of_an_ale_vector_episode_scores_its_evaluated_return():
    config = make_atari_config(env={"max_episode_frames": 800})
    evaluator = Evaluator(config)
    genome = GENOMES[2]
    recording = record_episode(evaluator, genome, 321)
    assert recording.episode_return == evaluator.evaluate([genome], [[321]]).returns[0][0]
    assert recording.frames[0].shape == (210, 160, 3)  # the emulator's own colour screens
    evaluator.close()


def test_new_atari_runs_store_the_vector_backend_and_other_envs_gymnasium():
    assert make_atari_config().resolved().env.backend == "ale_vector"
    assert make_config().resolved().env.backend == "gymnasium"
    chosen = make_atari_config(env={"backend": "gymnasium"}).resolved()
    assert chosen.env.backend == "gymnasium"


def test_the_vector_backend_is_refused_for_a_non_atari_env_at_its_field():
    with pytest.raises(ValidationError) as info:
        RunConfig.model_validate({"env": {"id": "CartPole-v1", "backend": "ale_vector"}})
    [error] = config_errors(info.value)
    assert error["field"] == "env.backend" and "Atari games only" in error["message"]


def test_a_config_stored_before_backends_and_numerics_reads_as_gymnasium_and_legacy():
    stored = json.loads((FIXTURES / "dne-frostbite-gymnasium.json").read_text())["config"]
    assert "backend" not in stored["env"] and "numerics" not in stored
    config = RunConfig.from_stored(stored)
    assert (config.env.backend, config.numerics) == ("gymnasium", "legacy")


def test_an_atari_elite_written_before_backends_existed_replays_its_recorded_returns():
    """Written by the code of commit fc8d5a1 (replays.json says how and on which CPUs): read
    as the gymnasium backend and legacy numerics, it plays its validation and test episodes
    to the returns it recorded."""
    name = "dne-frostbite-gymnasium.json"
    made_on = json.loads((FIXTURES / "replays.json").read_text())[name]["cpu_vendors"]
    if cpu_vendor() not in made_on:
        pytest.skip(f"recorded on {', '.join(made_on)} CPUs only; MKL rounds by vendor, and "
                    f"this one is {cpu_vendor()}")
    document = load_elite((FIXTURES / name).read_bytes())
    evaluator = Evaluator(document.config, cache_bytes=0)
    genome = document.genome_object()
    result = evaluator.evaluate([genome, genome], [document.validation.seeds,
                                                   document.test.seeds])
    assert result.returns == [document.validation.returns, document.test.returns]
    evaluator.close()


def test_slots_started_together_in_any_order_play_the_episodes_of_their_own_seeds():
    config = make_atari_config().env
    pool, alone = AlePool(config, 4), AlePool(config, 1)
    try:
        first = pool.start_many(np.array([3, 0, 2]), [30, 10, 20])
        for row, seed in enumerate((30, 10, 20)):
            assert np.array_equal(first[row], alone.start(0, seed))
    finally:
        pool.close()
        alone.close()


def test_a_stopped_evaluation_leaves_its_lanes_reusable_with_the_same_results(monkeypatch):
    from worker.evolution import evaluation
    from worker.evolution.exceptions import EvaluationInterrupted

    monkeypatch.setattr(evaluation, "STOP_CHECK_S", 0.0)  # ask at every step
    evaluator = Evaluator(make_atari_config(eval_slots=4, env={"max_episode_frames": 400}))
    expected = evaluator.evaluate(GENOMES, SEEDS).returns
    with pytest.raises(EvaluationInterrupted):
        evaluator.evaluate(GENOMES, SEEDS, should_stop=lambda: True)
    assert evaluator.evaluate(GENOMES, SEEDS).returns == expected
    evaluator.close()
