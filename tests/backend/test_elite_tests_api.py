"""Tests of any generation's elite through the API (SQLite and Postgres), and comparisons
scored by them: pending tests hold the verdict back, a failed one leaves its run out by name,
and a run past the budget is scored by the test of its generation at the budget."""

from __future__ import annotations

import pytest

from backend import crud
from tests.backend.factories import compared, evolve_into, make_client, tiny_config
from worker.evolution.config import RunConfig
from worker.evolution.elite_file import load_elite
from worker.evolution.episode_seeds import elite_test_seeds, selection_seeds
from worker.evolution.evaluation import Evaluator
from worker.replaying import execute_replay

API = "/api/v1"


def _run(client, group: str | None = None, **config) -> int:
    run_id = client.post(f"{API}/runs", json={"config": tiny_config(**config),
                                               "group": group}).json()["id"]
    evolve_into(client.app.state.sessions, run_id)
    return run_id


def test_a_test_of_any_generation_is_played_once_on_seeds_that_chose_nothing(database_url):
    with make_client(database_url) as client:
        run_id = _run(client)
        asked = client.post(f"{API}/runs/{run_id}/tests", json={"generation": 1, "episodes": 5})
        again = client.post(f"{API}/runs/{run_id}/tests", json={"generation": 1, "episodes": 5})
        latest = client.post(f"{API}/runs/{run_id}/tests", json={"episodes": 5}).json()
        listed = client.get(f"{API}/runs/{run_id}/tests").json()
        one = client.get(f"{API}/runs/{run_id}/tests/{asked.json()['id']}").json()
        document = load_elite(client.get(f"{API}/runs/{run_id}/elites/1").text)
        errors = {
            "generation": client.post(f"{API}/runs/{run_id}/tests",
                                      json={"generation": 99, "episodes": 5}),
            "episodes": client.post(f"{API}/runs/{run_id}/tests", json={"episodes": 101}),
            "run_id": client.post(f"{API}/runs/999/tests", json={"episodes": 5}),
            "test_id": client.get(f"{API}/runs/{run_id}/tests/999"),
        }
        zero = client.post(f"{API}/runs/{run_id}/tests", json={"episodes": 0})
    assert asked.status_code == 202 and asked.json()["status"] == "queued"
    assert again.json()["id"] == asked.json()["id"]  # one test per (run, generation, episodes)
    assert latest["generation"] == 2  # default: the latest elite
    assert [(t["generation"], t["episodes"]) for t in listed] == [(1, 5), (2, 5)]
    config = RunConfig.model_validate(tiny_config())
    assert one["status"] == "completed" and one["seeds"] == elite_test_seeds(config, 1, 5)
    assert not set(one["seeds"]) & selection_seeds(config, 1)
    validation = document.validation.returns
    assert one["validation_mean"] == pytest.approx(sum(validation) / len(validation))
    # The elite replays exactly: the stored returns are what the engine plays on those seeds.
    played = Evaluator(document.config).evaluate([document.genome_object()], [one["seeds"]])
    assert one["returns"] == played.returns[0]
    assert one["mean"] == pytest.approx(sum(one["returns"]) / 5)
    for field, response in errors.items():
        assert response.status_code in (404, 422), (field, response.json())
        assert response.json()["detail"][0]["field"] == field, response.json()
    assert zero.status_code == 422 and zero.json()["detail"][0]["field"] == "episodes"


def test_a_comparison_with_a_run_past_the_budget_scores_every_run_by_a_test_there(
        database_url):
    with make_client(database_url) as client:
        short = [_run(client, seed=s, max_generations=2, group="short") for s in (1, 2)]
        long = [_run(client, seed=s, max_generations=4, group="long") for s in (3, 4)]
        body = compared(client, {"groups": ["short", "long"], "test_episodes": 4})
        tests = {r: client.get(f"{API}/runs/{r}/tests").json() for r in short + long}
    finals = body["final_scores"]
    assert finals["ready"] and finals["score"] == "test" and finals["test_episodes"] == 4
    assert "ran past" in finals["frames_note"]
    for group, ids in (("short", short), ("long", long)):
        rows = finals["runs"][group]
        assert [r["run"] for r in rows] == ids
        for row in rows:
            [test] = tests[row["run"]]
            assert (test["generation"], test["episodes"]) == (row["generation"], 4)
            assert row["score"] == pytest.approx(test["mean"])
            assert row["bias"] == pytest.approx(row["validation"] - test["mean"])
    # The long runs are scored at the generation the short runs' budget bought, not their last.
    assert all(r["generation"] < 3 for r in finals["runs"]["long"])
    assert finals["groups"]["long"]["n"] == finals["groups"]["short"]["n"] == 2


def test_pending_tests_hold_back_the_verdict_and_a_failed_one_leaves_its_run_out_by_name(
        tmp_path):
    from harness.processes import redis_server

    # A queue and no worker: the tests wait, as they do while workers are busy.
    with redis_server(tmp_path) as redis_url, make_client(
            f"sqlite:///{tmp_path / 'hne.db'}", redis_url=redis_url) as client:
        ids = {g: [_run(client, seed=s, algorithm=a, group=g) for s in seeds]
               for g, a, seeds in (("ga", "ga", (1, 2, 3)), ("rs", "rs", (4, 5)))}
        request = {"groups": ["ga", "rs"], "test_episodes": 3}
        first = client.post(f"{API}/compare", json=request).json()["final_scores"]
        listed = {r: client.get(f"{API}/runs/{r}/tests").json() for g in ids.values() for r in g}
        sessions = client.app.state.sessions
        broken = ids["ga"][0]
        for run_id, [test] in listed.items():
            if run_id == broken:  # what a worker stores when playing it raised
                with sessions() as session:
                    crud.start_replay(session, test["replay_id"], "worker-1")
                    crud.finish_replay(session, test["replay_id"], player="worker-1",
                                       error="RuntimeError: the environment crashed")
            else:  # the job a worker runs
                execute_replay(sessions, test["replay_id"], render=False)
        then = client.post(f"{API}/compare", json=request).json()["final_scores"]
    assert first["ready"] is False and "pairs" not in first and "groups" not in first
    assert sorted(first["pending"]) == sorted(listed)
    assert "5 tests pending" in first["frames_note"]
    assert {r["test"] for rs in first["runs"].values() for r in rs} == {"queued"}
    assert all(r["score"] is None and r["validation"] is not None
               for rs in first["runs"].values() for r in rs)
    assert then["ready"] and then["pending"] == []
    assert then["left_out"] == [{"run": broken,
                                 "reason": "RuntimeError: the environment crashed"}]
    assert f"run {broken} is left out: RuntimeError" in then["frames_note"]
    assert then["groups"]["ga"]["n"] == 2 and then["groups"]["rs"]["n"] == 2
    row = next(r for r in then["runs"]["ga"] if r["run"] == broken)
    assert row["score"] is None and row["test"] == "failed"
