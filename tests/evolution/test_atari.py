"""Atari smoke test: Frostbite with the Nature-DQN net, a few individuals, a few thousand frames."""

from tests.factories import make_atari_config
from worker.evolution import loop
from worker.evolution.evaluation import Evaluator
from worker.evolution.genome import Genome


def test_frostbite_ga_generation_runs_with_the_nature_dqn_and_counts_skipped_frames():
    config = make_atari_config(max_generations=2)
    reports = list(loop.run(config))
    assert len(reports) == 2
    first = reports[0]
    assert first.policy_params == 1_693_362
    assert first.frames_evaluation % 4 == 0  # agent steps x frame-skip 4
    assert all(f >= 0 for f in first.fitness)
    assert reports[1].frames_total <= 2 * (3 + 3) * 1200


def test_frostbite_episode_is_reproducible_from_genome_and_seed():
    config = make_atari_config()
    genome = Genome(5).mutate(6, 0.005, "theta")
    first = Evaluator(config).evaluate([genome], [[21, 22]])
    again = Evaluator(config, cache_bytes=0).evaluate([genome], [[21, 22]])
    assert first.returns == again.returns and first.lengths == again.lengths


def test_frostbite_net_scores_alone_as_it_does_among_other_nets():
    config = make_atari_config(env={"max_episode_frames": 800})
    genomes = [Genome(i).mutate(50 + i, 0.005, "theta") for i in range(3)]
    seeds = [[31], [32], [33]]
    evaluator = Evaluator(config)
    together = evaluator.evaluate(genomes, seeds)
    alone = [evaluator.evaluate([g], [s]) for g, s in zip(genomes, seeds, strict=True)]
    assert [a.returns[0] for a in alone] == together.returns
    assert [a.lengths[0] for a in alone] == together.lengths


def test_frostbite_hne_generation_runs_with_a_generated_nature_dqn():
    config = make_atari_config(encoding="hyper", max_generations=1,
                               env={"max_episode_frames": 400})
    (report,) = list(loop.run(config))
    assert report.policy_params == 1_693_362 and report.genome_size < report.policy_params / 5
    assert [s.name for s in report.weight_stats] == ["conv1", "conv2", "conv3", "dense", "out"]
    assert set(report.layer_scales) == {f"{n}.weight" for n in
                                        ("conv1", "conv2", "conv3", "dense", "out")}
