"""Compare over runs of several environments: each scored at its own budget, tested in its own
table with Holm over all of them, and no curve, interval or test that pools different games."""

from __future__ import annotations

import json

import pytest

from backend.atari5 import human_normalised, predict
from backend.comparison import holm
from tests.backend.factories import compared, evolve_into, make_client, tiny_config
from worker.evolution.presets import ATARI_5

ENVS = {"CartPole-v1": {}, "Acrobot-v1": {"max_episode_frames": 120}}


def _tables(body: dict) -> dict:
    """Each environment's final-score table."""
    return {env: entry["final_scores"] for env, entry in body["by_environment"].items()}


def _runs(client, env: str, group: str, algorithm: str, seeds=(1, 2)) -> list[int]:
    ids = []
    for seed in seeds:
        config = tiny_config(seed=seed, algorithm=algorithm, max_generations=2,
                             env={"id": env, **ENVS[env]})
        run_id = client.post("/api/v1/runs", json={"config": config, "group": group}).json()["id"]
        evolve_into(client.app.state.sessions, run_id)
        ids.append(run_id)
    return ids


def test_runs_on_two_environments_get_a_table_each_at_its_own_budget_and_one_holm_family(
        database_url):
    with make_client(database_url) as client:
        for env in ENVS:
            for algorithm in ("ga", "rs"):
                _runs(client, env, algorithm, algorithm)
        body = compared(client, {"groups": ["ga", "rs"]})
        frames = {env: [client.get(f"/api/v1/runs/{r['run']}").json()["frames_total"]
                        for runs in table["runs"].values() for r in runs]
                  for env, table in _tables(body).items()}
        margin = compared(client, {
            "groups": ["ga", "rs"], "margin": 10, "margin_unit": "percent", "reference": "ga"})
        _runs(client, "CartPole-v1", "ga-only-here", "ga")
        absent = client.post("/api/v1/compare", json={
            "groups": ["ga", "ga-only-here"], "margin": 10, "margin_unit": "percent",
            "reference": "ga-only-here"})
        points = client.post("/api/v1/compare", json={"groups": ["ga", "rs"], "margin": 5})
        plan = client.post("/api/v1/compare", json={"groups": ["ga", "rs"], "plan_effect": 5})
        asked = client.post("/api/v1/compare", json={"groups": ["ga", "rs"],
                                                     "at_frames": min(map(min, frames.values()))})
        cartpole = {g: [r["run"] for r in runs]
                    for g, runs in _tables(body)["CartPole-v1"]["runs"].items()}
        one = compared(client, {"runs": cartpole["ga"] + cartpole["rs"]})
    assert body["environments"] == ["Acrobot-v1", "CartPole-v1"]
    assert body["final_scores"] is None and body["curves"] is None
    assert "2 environments (Acrobot-v1, CartPole-v1)" in body["final_scores_note"]
    assert "share no axis" in body["curves_note"]
    tables = _tables(body)
    for env, table in tables.items():
        # Each environment's budget is the fewest frames one of its own runs used.
        assert table["at_frames"] == min(frames[env]), env
        assert set(table["groups"]) == {"ga", "rs"} and table["adjusted_over"] == 2
        scores = {g: [r["score"] for r in runs] for g, runs in table["runs"].items()}
        assert len(scores["ga"]) == len(scores["rs"]) == 2
        # The aggregates read the scores this environment's table was scored with.
        shown = body["aggregates"]["per_environment"][env]["profile"]
        assert (shown["taus"][0], shown["taus"][-1]) == (min(scores["ga"] + scores["rs"]),
                                                         max(scores["ga"] + scores["rs"]))
    assert tables["Acrobot-v1"]["at_frames"] != tables["CartPole-v1"]["at_frames"]
    for env, entry in body["by_environment"].items():  # each environment's own curves
        assert set(entry["curves"]["groups"]) == {"ga", "rs"}, env
        assert entry["curves"]["frames"][-1] == min(frames[env]), env
    raw = [tables[env]["pairs"][0]["p_value"] for env in body["environments"]]
    adjusted = [tables[env]["pairs"][0]["p_adjusted"] for env in body["environments"]]
    assert adjusted == holm(raw)  # one family over both tables, not one per table
    # A percent margin is taken of the reference group's mean on each environment.
    for env, table in _tables(margin).items():
        ga = table["groups"]["ga"]["mean"]
        assert table["margin"] == pytest.approx(0.1 * abs(ga)), env
    assert absent.status_code == 422
    assert absent.json()["detail"][0]["field"] == "reference"
    assert "on Acrobot-v1" in absent.json()["detail"][0]["message"]
    # A margin or an effect in score points means something else on each environment.
    for response, field in ((points, "margin_unit"), (plan, "plan_effect")):
        assert response.status_code == 422, response.json()
        assert response.json()["detail"][0]["field"] == field
        assert "2 environments (Acrobot-v1, CartPole-v1)" in response.json()["detail"][0][
            "message"]
    assert "at the " in asked.json()["final_scores_note"]
    assert all(t["at_frames"] == min(map(min, frames.values()))
               for t in _tables(asked.json()).values())
    # Runs of one environment keep the one table and the curves, as before.
    assert one["environments"] == ["CartPole-v1"] and one["by_environment"] is None
    assert one["final_scores"]["groups"] == tables["CartPole-v1"]["groups"]
    assert one["final_scores"]["adjusted_over"] == 1 and one["curves"] is not None
    pair = one["final_scores"]["pairs"][0]
    assert pair["p_adjusted"] == pair["p_value"] == tables["CartPole-v1"]["pairs"][0]["p_value"]
    json.dumps(body, allow_nan=False)


@pytest.mark.atari
def test_atari5_is_predicted_from_real_runs_of_the_five_games_through_the_api(tmp_path):
    """Atari-5 end to end: a real (tiny) run of each game through the engine and the API.

    Five Nature-CNN runs of the least a prediction needs: two individuals, one validation and
    one test episode, each capped at 200 frames (the prediction is checked against the formula
    on whatever the tests score, so longer episodes would pin nothing more), and each run's
    initial diagnostics over 1.7M weights: about 20 s. Not fewer frames: NameThisGame's reset
    plays more than 100 frames that count toward the cap, so under it every episode is
    truncated at its first step, and the diagnostics' random play reset the game 2,066 times
    (33 ms each: the test took 94-117 s at a 16-frame cap)."""
    with make_client(f"sqlite:///{tmp_path / 'atari5.db'}") as client:
        for game in ATARI_5:
            config = {"env": {"id": f"ALE/{game}-v5", "max_episode_frames": 200},
                      "population_size": 2, "truncation": 1, "elite_candidates": 1,
                      "validation_episodes": 1, "test_episodes": 1, "max_generations": 1,
                      "eval_slots": 2, "seed": 1}
            run = client.post("/api/v1/runs", json={"config": config, "group": "GA"})
            assert run.status_code == 201, run.json()
            evolve_into(client.app.state.sessions, run.json()["id"])
        body = compared(client, {"groups": ["GA"]})
    assert body["environments"] == sorted(f"ALE/{g}-v5" for g in ATARI_5)
    predicted = body["aggregates"]["atari5"]["groups"]["GA"]
    finals = {env.split("/")[1][:-3]: table["runs"]["GA"][0]["score"]
              for env, table in _tables(body).items()}
    assert all(table["score"] == "test" for table in _tables(body).values())
    assert {g: predicted["games"][g]["mean"] for g in ATARI_5} == finals
    assert predicted["predicted_median"] == pytest.approx(
        predict({g: human_normalised(g, finals[g]) for g in ATARI_5}), rel=1e-12)
