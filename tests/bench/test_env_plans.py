"""Issue #33's plans. MinAtar: its normaliser puts each game's random score at 0 and its best run
at 1 for every arm alike, its aggregate waits for every game and reads only the seeds every arm
finished, and its primary contrast counts games won by GA-DNE over RS against the plan's 3.
The 10M follow-up: the 2M plan's settings but its budget, on its three games, answering yes
with one game won. MuJoCo: its margins come from Salimans et al.'s table, and every arm gets
its settings."""

from __future__ import annotations

import env_plans
import numpy as np
import pytest
from study import STUDIES, method_config

from worker.evolution.config import RunConfig
from worker.evolution.environments import ENVIRONMENTS

import _minatar_10m as minatar_10m
import _mujoco_plan as mujoco_plan


def _finals(seeds=range(5), games=env_plans.MINATAR_GAMES):
    """Made-up final scores: GA-DNE above GA-HNE above RS on every game, per seed."""
    return {g: {"GA-DNE": {s: 10.0 + s for s in seeds}, "GA-HNE": {s: 6.0 + s for s in seeds},
                "RS": {s: 2.0 + s for s in seeds}} for g in games}


def test_the_normaliser_maps_random_to_zero_and_the_best_run_to_one_for_every_arm():
    random = ENVIRONMENTS["MinAtar/Breakout-v1"].random_score
    out = env_plans.normalise({"Breakout": {"GA-DNE": [random, 8.0], "RS": [4.0]}})
    assert out["Breakout"]["GA-DNE"].tolist() == [0.0, 1.0]
    assert out["Breakout"]["RS"].tolist() == pytest.approx([(4.0 - random) / (8.0 - random)])


def test_the_normaliser_gives_zeros_when_no_run_beat_random():
    random = ENVIRONMENTS["MinAtar/Seaquest-v1"].random_score
    out = env_plans.normalise({"Seaquest": {"GA-DNE": [random], "RS": [random - 0.1]}})
    assert out["Seaquest"]["RS"].tolist() == [0.0]


def test_the_aggregate_waits_for_every_game():
    text = env_plans.minatar_aggregate(_finals(games=env_plans.MINATAR_GAMES[:4]))
    assert text.startswith("The aggregate waits") and "Breakout (5 seeds" in text


def test_the_aggregate_reads_only_seeds_every_arm_finished_and_orders_the_arms():
    finals = _finals()
    del finals["Freeway"]["RS"][4]
    text = env_plans.minatar_aggregate(finals)
    assert "**Interim**: 4 of the plan's 5 seeds" in text and "seeds 0, 1, 2, 3," in text
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines()}
    iqm = {arm: float(rows[arm].split(" | ")[1]) for arm in env_plans.MINATAR_ARMS}
    assert iqm["GA-DNE"] > iqm["GA-HNE"] > iqm["RS"] >= 0
    assert "| GA-DNE > RS | 1.000 |" in text  # every GA-DNE run above every RS run
    assert "stratified bootstrap" in text  # 5 games x 4 seeds = 20 scores: intervals drawn


def test_the_primary_contrast_needs_three_games_won_and_says_interim_before_all_finish():
    won = dict.fromkeys(env_plans.MINATAR_GAMES, "a>b")
    assert "criterion (3) holds" in env_plans.minatar_primary(won)
    two = {**won, "Asterix": "inconclusive", "Seaquest": "a<b", "Freeway": "inconclusive"}
    assert "only 2 of 5 games" in env_plans.minatar_primary(two)
    assert "criterion (3) fails" in env_plans.minatar_primary(two)
    pending = {g: v for g, v in won.items() if g != "Freeway"}
    assert env_plans.minatar_primary(pending).count("not finished") == 1
    assert "**Interim**" in env_plans.minatar_primary(pending)


def test_the_minatar_studies_run_the_plans_settings_for_every_arm_in_turn():
    studies = STUDIES["minatar"]
    assert [s.name for s in studies] == [f"MinAtar {g}" for g in env_plans.MINATAR_GAMES]
    for study in studies:
        assert study.in_turn and study.preregistered and study.margin_percent is None
        assert [w for _, w in study.method_waves] == [[s] for s in range(5)]
        for method, arm in env_plans.MINATAR_ARMS.items():
            config = RunConfig.model_validate({**study.config, **arm, "seed": 0})
            assert config.env.id == env_plans.minatar_env(study.name.split()[-1])
            assert (config.max_frames, config.population_size, config.truncation,
                    config.test_episodes) == (2_000_000, 64, 8, 30), method
            assert config.max_generations == 100_000  # the budget ends a run
            # C and E as every run of the study so far had them, whatever priors say later
            assert config.validation_split == (3, 5), method


def test_the_10m_follow_up_changes_only_the_budget_and_answers_yes_with_one_game_won():
    at_2m = {s.name.split()[1]: s for s in STUDIES["minatar"]}
    for study in STUDIES["minatar-10m"]:
        game = study.name.split()[1]
        assert study.slug == f"minatar-{game.lower()}-10m" and study.in_turn
        assert {**study.config, "max_frames": 2_000_000} == at_2m[game].config
        assert study.budget == 10_000_000 and study.methods == at_2m[game].methods
    assert [s.name.split()[1] for s in STUDIES["minatar-10m"]] == list(minatar_10m.GAMES)
    one = {"Freeway": "a>b", "Seaquest": "inconclusive", "Asterix": "a<b"}
    assert "on 3 of MinAtar's 5 games at budgets up to 10M" in minatar_10m.primary(one)
    assert "answered no" in minatar_10m.primary({**one, "Freeway": "inconclusive"})
    assert "**Interim**" in minatar_10m.primary({"Freeway": "a>b"})
    # The plan's correction: the stricter reading over its two looks (2M, then 10M) at 0.025.
    ps = {"Freeway": 0.03, "Seaquest": 0.6, "Asterix": 0.01}
    assert "| Freeway | GA-DNE > RS | 0.03 | no |" in minatar_10m.primary(one, ps)
    assert "| Freeway | GA-DNE > RS | 0.01 | yes |" in minatar_10m.primary(
        one, {**ps, "Freeway": 0.01})
    assert "| Asterix | RS > GA-DNE | 0.01 | no |" in minatar_10m.primary(one, ps)
    # The outcome gives both readings: the plan's (α = 0.05) and the stricter one.
    assert "on 3 of MinAtar's 5 games" in minatar_10m.primary(one, ps) and (
        "at the second look's α = 0.025, it beats random search on none of these games: on 2 of"
        " the 5, so not clearly on 3.") in minatar_10m.primary(one, ps)
    assert "α = 0.025, it beats random search on Freeway of these games: on 3 of the 5." in \
        minatar_10m.primary(one, {**ps, "Freeway": 0.01})
    assert "second look" not in minatar_10m.primary({"Freeway": "a>b"}, ps)  # interim


def test_the_plan_names_its_seeds_budget_and_criterion():
    text = env_plans.minatar_plan()
    assert "Seeds **0–4**" in text and "2,000,000 agent steps" in text
    assert "**at least 3 of the\n5 games**" in text
    assert np.isclose(ENVIRONMENTS["MinAtar/SpaceInvaders-v1"].random_score, 3.9)


def test_the_mujoco_margins_are_a_tenth_of_the_way_from_random_to_trpo_at_5m():
    # frozen as measured when the plan was written: a new measurement moves no margin
    measured = {e: ENVIRONMENTS[e].random_score for e in mujoco_plan.MUJOCO_ENVS}
    assert measured == mujoco_plan.RANDOM_SCORES
    hopper = 0.1 * (3403.46 - ENVIRONMENTS["Hopper-v5"].random_score)
    cheetah = 0.1 * (2385.79 - ENVIRONMENTS["HalfCheetah-v5"].random_score)
    assert mujoco_plan.margin("Hopper-v5") == pytest.approx(hopper, abs=0.05)
    assert mujoco_plan.margin("HalfCheetah-v5") == pytest.approx(cheetah, abs=0.05)


def test_the_mujoco_studies_give_every_arm_the_plans_budget_policy_and_seeds():
    studies = STUDIES["mujoco"]
    assert [s.name for s in studies] == ["MuJoCo Hopper-v5", "MuJoCo HalfCheetah-v5"]
    for study in studies:
        env_id = study.name.split()[-1]
        assert study.in_turn and study.preregistered
        assert study.margin_points == mujoco_plan.margin(env_id)
        assert [w for _, w in study.method_waves] == [[s] for s in range(5)]
        for method in mujoco_plan.MUJOCO_ARMS:
            config = RunConfig.model_validate(method_config(study, method, 3))
            assert (config.env.id, config.seed, config.max_frames, config.test_episodes) == (
                env_id, 3, 2_000_000, 30), method
            assert tuple(config.policy.hidden_sizes) == (64, 64)
            assert config.policy.observation_norm == "running"
            if config.algorithm == "es":
                assert (config.population_size, config.es.sigma, config.es.learning_rate) \
                    == (32, 0.02, 0.01)
                assert config.validation_split == (1, 5)  # ES validates its mean
            else:
                assert config.validation_split == (3, 5)  # pinned, not from episode priors
    text = mujoco_plan.mujoco_plan()
    assert "Seeds **0–4**" in text and "**2,000,000 timesteps per run**" in text
    assert "ES-HNE vs ES-DNE, per task" in text and "| Hopper-v5 | 17 | 3403.46 | 338.6 |" in text
