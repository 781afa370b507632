"""Sweeps through the REST API, on SQLite and Postgres: points, groups and seeds; admission of
waiting runs never past ``parallel``; scores and intervals as compare gives them; cancel,
pause and resume as a whole; every refusal names its field."""

from __future__ import annotations

import pytest

from backend import crud
from tests.backend.factories import evolve_into, make_client, tiny_config

API = "/api/v1"


def _grid(**body) -> dict:
    """A 2 × 2 grid on the tiny CartPole config, 2 seeds per point."""
    return {"config": tiny_config(max_generations=2), "seeds": 2, "parallel": 3,
            "fields": [{"field": "sigma", "values": [0.02, 0.1]},
                       {"field": "truncation", "values": [2, 3]}], **body}


def _admit(client) -> list[int]:
    with client.app.state.sessions() as session:
        return crud.admit_waiting(session)


def _play_queued(client) -> list[int]:
    """Play every queued run of the installation to its end, in this process."""
    queued = client.get(f"{API}/runs", params={"status": "queued", "limit": 500}).json()
    ids = sorted(r["id"] for r in queued["items"])
    for run_id in ids:
        evolve_into(client.app.state.sessions, run_id)
    return ids


def test_a_grid_sweep_makes_a_group_per_point_and_its_seeds_seed_major(database_url):
    with make_client(database_url) as client:
        response = client.post(f"{API}/sweeps", json=_grid(name="first"))
        assert response.status_code == 201, response.text
        sweep = response.json()
        every = client.get(f"{API}/runs", params={"limit": 500, "order": "asc"}).json()["items"]
    # The sweep's own runs (a shared Postgres may hold another test's late write).
    runs = [r for r in every if r["sweep_id"] == sweep["id"]]
    assert [p["values"] for p in sweep["points"]] == [
        {"sigma": 0.02, "truncation": 2}, {"sigma": 0.02, "truncation": 3},
        {"sigma": 0.1, "truncation": 2}, {"sigma": 0.1, "truncation": 3}]
    assert sweep["name"] == "first" and sweep["status"] == "running"
    assert sweep["runs"] == {"queued": 3, "waiting": 5}
    assert sweep["estimate"]["runs"] == 8 and sweep["estimate"]["points"] == 4
    # Seed-major: every point's first seed, then every point's second.
    assert [(r["sweep_point"], r["seed"]) for r in runs] == [
        (0, 1), (1, 1), (2, 1), (3, 1), (0, 2), (1, 2), (2, 2), (3, 2)]
    assert [r["status"] for r in runs] == ["queued"] * 3 + ["waiting"] * 5
    for run in runs:
        point = sweep["points"][run["sweep_point"]]
        assert run["group"] == point["group"] and run["sweep_id"] == sweep["id"]
        assert run["config"]["sigma"] == point["values"]["sigma"]
        assert run["config"]["truncation"] == point["values"]["truncation"]
        assert run["config"]["max_generations"] == 2
    assert len({p["group"] for p in sweep["points"]}) == 4


def test_waiting_runs_are_admitted_as_others_end_and_never_more_than_parallel(database_url):
    with make_client(database_url) as client:
        sweep = client.post(f"{API}/sweeps", json=_grid(parallel=2)).json()
        assert _admit(client) == []  # two are queued already: nothing more may start
        played = []
        while True:
            batch = _play_queued(client)
            counts = client.get(f"{API}/sweeps/{sweep['id']}").json()["runs"]
            assert counts.get("queued", 0) + counts.get("running", 0) == 0
            admitted = _admit(client)
            assert len(admitted) <= 2
            if not admitted:
                break
            played += batch
        body = client.get(f"{API}/sweeps/{sweep['id']}").json()
        compared = client.post(f"{API}/compare", json={
            "groups": [p["group"] for p in body["points"]]}).json()
    assert body["status"] == "completed" and body["runs"] == {"completed": 8}
    assert body["scoring"]["score"] == compared["final_scores"]["score"] == "test"
    # The sweep's GETs asked for its runs' tests, and the same tests score the compare.
    assert body["scoring"]["pending"] == [] and compared["final_scores"]["ready"]
    for point in body["points"]:
        group = compared["final_scores"]["groups"][point["group"]]
        assert point["n"] == 2 and point["mean"] == group["mean"]
        assert (point["ci_low"], point["ci_high"]) == (group["ci_low"], group["ci_high"])
        assert sorted(r["score"] for r in point["runs"]) == sorted(
            r["score"] for r in compared["final_scores"]["runs"][point["group"]])
    best = max(body["points"], key=lambda p: p["mean"])
    assert body["best"]["index"] == best["index"] and "winner's curse" in body["best"]["note"]


def test_cancelling_a_sweep_cancels_its_unfinished_runs_and_admits_nothing_more(database_url):
    with make_client(database_url) as client:
        sweep = client.post(f"{API}/sweeps", json=_grid(parallel=1)).json()
        first = _play_queued(client)
        cancelled = client.post(f"{API}/sweeps/{sweep['id']}/cancel").json()
        again = client.post(f"{API}/sweeps/{sweep['id']}/cancel")
        admitted = _admit(client)
        finished = client.get(f"{API}/runs/{first[0]}").json()
    assert cancelled["status"] == "cancelled" and cancelled["runs"] == {
        "completed": 1, "cancelled": 7}
    assert finished["status"] == "completed"  # its results stay
    assert admitted == []
    assert again.status_code == 409 and again.json()["detail"][0]["field"] == "sweep_id"


def test_a_paused_sweep_admits_nothing_until_resumed(database_url):
    with make_client(database_url) as client:
        sweep = client.post(f"{API}/sweeps", json=_grid(parallel=1)).json()
        paused = client.post(f"{API}/sweeps/{sweep['id']}/pause").json()
        assert paused["status"] == "paused" and paused["runs"] == {"paused": 1, "waiting": 7}
        assert _admit(client) == []
        resumed = client.post(f"{API}/sweeps/{sweep['id']}/resume").json()
    assert resumed["status"] == "running" and resumed["runs"] == {"queued": 1, "waiting": 7}


def test_a_random_sweep_draws_the_same_points_from_the_same_seed(database_url):
    fields = [{"field": "sigma", "low": 0.001, "high": 0.1, "scale": "log"},
              {"field": "truncation", "low": 2, "high": 6, "integer": True},
              {"field": "hyper.z_dim", "values": [4, 8, 16]}]
    body = {"config": tiny_config(encoding="hyper", hyper={"sizing": "explicit"}),
            "mode": "random", "samples": 6, "fields": fields}
    with make_client(database_url) as client:
        first = client.post(f"{API}/sweeps-check", json={**body, "sweep_seed": 7}).json()
        again = client.post(f"{API}/sweeps-check", json={**body, "sweep_seed": 7}).json()
        other = client.post(f"{API}/sweeps-check", json={**body, "sweep_seed": 8}).json()
    values = [p["values"] for p in first["points"]]
    assert values == [p["values"] for p in again["points"]] != [
        p["values"] for p in other["points"]]
    assert len(values) == 6 and first["estimate"]["runs"] == 18
    for v in values:
        assert 0.001 <= v["sigma"] <= 0.1 and isinstance(v["truncation"], int)
        assert 2 <= v["truncation"] <= 6 and v["hyper.z_dim"] in (4, 8, 16)


@pytest.mark.parametrize(("change", "field"), [
    ({"fields": [{"field": "sigmaa", "values": [0.1]}]}, "fields.0.field"),
    ({"fields": [{"field": "sigma", "values": [0.1, -1.0]}]}, "fields.0.values"),
    ({"fields": [{"field": "sigma", "low": 0.01, "high": 0.1}]}, "fields.0.values"),
    ({"fields": [{"field": "seed", "values": [1, 2]}]}, "fields.0.field"),
    ({"fields": [{"field": "sigma", "values": [0.1]},
                 {"field": "env.id", "values": ["CartPole-v1", "Acrobot-v1"]}]}, "fields.1.field"),
    ({"fields": [{"field": "max_generations.x", "values": [1]}]}, "fields.0.field"),
    ({"fields": [{"field": "sigma", "values": [0.1]}, {"field": "sigma", "values": [1]}]},
     "fields.1.field"),
    ({"mode": "random", "fields": [{"field": "sigma", "low": 0.1, "high": 1}]}, "samples"),
    ({"mode": "random", "samples": 2, "fields": [
        {"field": "sigma", "low": -1, "high": 1, "scale": "log"}]}, "fields.0.low"),
    ({"seeds": 100, "fields": [{"field": "sigma", "values": [x / 100 for x in range(1, 21)]}]},
     "fields"),
    ({"max_total_frames": 10}, "max_total_frames"),
    ({"max_hours": 1}, "max_hours"),
])
def test_a_sweep_that_cannot_be_made_is_refused_naming_the_field(database_url, change, field):
    body = {**_grid(), **change}
    with make_client(database_url) as client:
        created = client.post(f"{API}/sweeps", json=body)
        checked = client.post(f"{API}/sweeps-check", json=body)
        stored = client.get(f"{API}/sweeps").json()["total"]
        runs = sum(r["sweep_id"] is not None for r in client.get(
            f"{API}/runs", params={"limit": 500}).json()["items"])  # a sweep's, not a stray
    for response in (created, checked):
        assert 400 <= response.status_code < 500, response.text
        assert response.json()["detail"][0]["field"] == field, response.text
    assert stored == runs == 0  # nothing was stored


def test_sweeps_are_listed_newest_first_and_an_unknown_one_is_a_404(database_url):
    with make_client(database_url) as client:
        ids = [client.post(f"{API}/sweeps", json=_grid(name=n)).json()["id"] for n in "ab"]
        listed = client.get(f"{API}/sweeps").json()
        missing = client.get(f"{API}/sweeps/999")
    assert [s["id"] for s in listed["items"]] == ids[::-1] and listed["total"] == 2
    assert listed["items"][0]["fields"] == ["sigma", "truncation"]
    assert missing.status_code == 404 and missing.json()["detail"][0]["field"] == "sweep_id"


def test_a_waiting_run_can_be_started_before_its_turn_and_cancelled_alone(database_url):
    with make_client(database_url) as client:
        sweep = client.post(f"{API}/sweeps", json=_grid(parallel=1)).json()
        runs = client.get(f"{API}/runs", params={"status": "waiting", "order": "asc"}).json()
        first, second = (r["id"] for r in runs["items"][:2])
        started = client.post(f"{API}/runs/{first}/resume").json()
        cancelled = client.post(f"{API}/runs/{second}/cancel").json()
        paused = client.post(f"{API}/runs/{runs['items'][2]['id']}/pause")
        counts = client.get(f"{API}/sweeps/{sweep['id']}").json()["runs"]
    assert started["status"] == "queued" and cancelled["status"] == "cancelled"
    assert paused.status_code == 409 and paused.json()["detail"][0]["field"] == "status"
    assert counts == {"queued": 2, "cancelled": 1, "waiting": 5}


def test_a_sweep_check_warns_of_each_points_sizes_naming_the_points(database_url):
    body = {"config": tiny_config(encoding="hyper", hyper={"sizing": "explicit"}),
            "fields": [{"field": "hyper.z_dim", "values": [4, 8]}]}
    with make_client(database_url) as client:
        warnings = client.post(f"{API}/sweeps-check", json=body).json()["estimate"]["warnings"]
    assert [w.split(":")[0] for w in warnings if "compresses nothing" in w] == ["point 0",
                                                                                  "point 1"]

