import numpy as np

from tests.factories import make_config, make_genome
from worker.evolution import recording
from worker.evolution.evaluation import Evaluator
from worker.evolution.recording import record_episode


def test_a_recorded_episode_scores_exactly_as_evaluation_does():
    evaluator = Evaluator(make_config())
    for genome, seed in ((make_genome(3, mutations=2), 41), (make_genome(8), 7)):
        played = record_episode(evaluator, genome, seed)
        evaluated = evaluator.evaluate([genome], [[seed]])
        assert played.episode_return == evaluated.returns[0][0]
        assert played.length == evaluated.lengths[0][0]
        assert played.frames[0].ndim == 3 and played.frames[0].shape[2] == 3


def test_long_episodes_are_thinned_to_at_most_max_frames(monkeypatch):
    evaluator = Evaluator(make_config())
    genome = next(g for g in (make_genome(s) for s in range(1, 40))
                  if evaluator.evaluate([g], [[5]]).lengths[0][0] > 40)
    played = record_episode(evaluator, genome, 5, max_frames=10)
    assert len(played.frames) <= 10 and played.stride > 1
    assert len(played.frames) >= played.length // played.stride // 2
    assert all(isinstance(f, np.ndarray) for f in played.frames)
    # By default a whole CartPole episode (up to 500 steps) fits in DEFAULT_MAX_FRAMES frames
    # or is thinned to it, and scores what evaluation scores.
    full = record_episode(evaluator, genome, 5)
    assert len(full.frames) <= recording.DEFAULT_MAX_FRAMES
    assert full.episode_return == evaluator.evaluate([genome], [[5]]).returns[0][0]
