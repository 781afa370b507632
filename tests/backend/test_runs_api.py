"""Runs through the REST API, on SQLite and Postgres."""

from __future__ import annotations

from tests.backend.factories import make_client, tiny_config


def _fields(response) -> list[str]:
    return [d["field"] for d in response.json()["detail"]]


def test_health_reports_the_database(database_url):
    with make_client(database_url) as client:
        body = client.get("/api/v1/health").json()
    assert body["status"] == "ok" and body["database"] == "ok"


def test_presets_environments_and_config_schema_are_listed(database_url):
    with make_client(database_url) as client:
        presets = client.get("/api/v1/presets").json()
        envs = client.get("/api/v1/environments").json()
        schema = client.get("/api/v1/schema/config").json()
    assert {"cartpole-quick", "frostbite-paper-dne", "frostbite-paper-hne"} <= {
        p["name"] for p in presets}
    assert "ALE/Frostbite-v5" in {e["id"] for e in envs}
    assert "population_size" in schema["properties"]


def test_create_run_from_a_preset_with_overrides(database_url):
    with make_client(database_url) as client:
        response = client.post("/api/v1/runs", json={
            "name": "first", "group": "g", "tags": ["a"], "preset": "cartpole-quick",
            "config": {"sigma": 0.02, "env": {"id": "Acrobot-v1"}}})
        assert response.status_code == 201, response.text
        run = response.json()
        assert run["status"] == "queued" and run["name"] == "first"
        assert run["config"]["sigma"] == 0.02 and run["config"]["population_size"] == 64
        assert run["env_id"] == "Acrobot-v1" and run["group"] == "g"
        assert run["genome_size"] == run["policy_params"] == 6 * 64 + 64 + 64 * 64 + 64 + 64 * 3 + 3
        assert client.get(f"/api/v1/runs/{run['id']}").json()["id"] == run["id"]


def test_repeats_create_one_run_per_seed_in_one_group(database_url):
    with make_client(database_url) as client:
        created = client.post("/api/v1/runs", json={"config": tiny_config(seed=5),
                                                    "repeats": 3}).json()
        runs = [client.get(f"/api/v1/runs/{i}").json() for i in created["siblings"]]
    assert [r["seed"] for r in runs] == [5, 6, 7]
    assert len({r["group"] for r in runs}) == 1 and runs[0]["group"]


def test_bad_input_is_a_4xx_naming_the_field(database_url):
    with make_client(database_url, max_population=100) as client:
        post = lambda body: client.post("/api/v1/runs", json=body)  # noqa: E731
        assert _fields(post({"config": {"sigmaa": 1}})) == ["config.sigmaa"]
        assert _fields(post({"config": {"sigma": -1}})) == ["config.sigma"]
        assert _fields(post({"config": {"env": {"id": "Evil-v0"}}})) == ["config.env.id"]
        assert _fields(post({"preset": "nope"})) == ["preset"]
        assert _fields(post({"repeats": "many"})) == ["repeats"]
        assert _fields(post({"colour": "red"})) == ["colour"]
        limited = post({"config": {"population_size": 500, "truncation": 10}})
        assert limited.status_code == 422 and _fields(limited) == ["config.population_size"]
        assert client.get("/api/v1/runs/999").status_code == 404
        assert _fields(client.get("/api/v1/runs?limit=0")) == ["limit"]
        not_json = client.post("/api/v1/runs", content=b"{nope",
                               headers={"content-type": "application/json"})
        assert not_json.status_code == 422


def test_oversized_request_body_is_refused(database_url):
    with make_client(database_url, max_request_bytes=1000) as client:
        response = client.post("/api/v1/runs", json={"notes": "x" * 5000})
    assert response.status_code == 413 and _fields(response) == ["body"]


def test_list_filters_sorts_and_paginates(database_url):
    with make_client(database_url) as client:
        for i, (env, algorithm) in enumerate([("CartPole-v1", "ga"), ("Acrobot-v1", "ga"),
                                              ("CartPole-v1", "rs")]):
            client.post("/api/v1/runs", json={"name": f"r{i}", "tags": [f"t{i % 2}"],
                                              "config": {"env": {"id": env},
                                                         "algorithm": algorithm}})
        get = lambda query: client.get(f"/api/v1/runs?{query}").json()  # noqa: E731
        assert get("")["total"] == 3
        assert [r["name"] for r in get("env=CartPole-v1&sort=name&order=asc")["items"]] == [
            "r0", "r2"]
        assert [r["name"] for r in get("algorithm=rs")["items"]] == ["r2"]
        assert {r["name"] for r in get("tag=t0")["items"]} == {"r0", "r2"}
        page = get("limit=2&offset=2&sort=id&order=asc")
        assert page["total"] == 3 and [r["name"] for r in page["items"]] == ["r2"]


def test_q_finds_runs_by_a_part_of_their_name_in_any_case_wildcards_as_text(database_url):
    with make_client(database_url) as client:
        for name in ("Alpha 50% sticky", "beta_1", "betax1", "gamma"):
            client.post("/api/v1/runs", json={"name": name, "config": tiny_config()})

        def names(q: str) -> list[str]:
            body = client.get("/api/v1/runs", params={"q": q, "sort": "name", "order": "asc"})
            return [r["name"] for r in body.json()["items"]]

        assert names("ALPHA") == ["Alpha 50% sticky"]
        assert names("%") == ["Alpha 50% sticky"]  # not "anything"
        assert names("_") == ["beta_1"]  # not "any one character"
        assert names("beta") == ["beta_1", "betax1"]
        assert names("nothing like it") == []
        too_long = client.get("/api/v1/runs", params={"q": "x" * 201})
    assert too_long.status_code == 422 and too_long.json()["detail"][0]["field"] == "q"


def test_patch_and_delete(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"name": "old"}).json()["id"]
        patched = client.patch(f"/api/v1/runs/{run_id}", json={"name": "new", "tags": ["x"],
                                                               "notes": "hi"}).json()
        assert (patched["name"], patched["tags"], patched["notes"]) == ("new", ["x"], "hi")
        assert client.patch(f"/api/v1/runs/{run_id}", json={"status": "completed"}
                            ).status_code == 422
        assert client.delete(f"/api/v1/runs/{run_id}").status_code == 204
        assert client.get(f"/api/v1/runs/{run_id}").status_code == 404


def test_an_error_message_never_repeats_the_field_it_is_at(database_url):
    """The shape carries the field; clients print "field: message" ("repeats: repeats: at
    most 50" before, issue 31)."""
    with make_client(database_url, max_population=100) as client:
        answers = [client.post("/api/v1/runs", json={"repeats": 500}),
                   client.post("/api/v1/runs", json={"preset": "nope"}),
                   client.post("/api/v1/runs", json={"config": {"population_size": 1000}}),
                   client.post("/api/v1/compare", json={"groups": ["no-such-group"]}),
                   client.post("/api/v1/runs", json={"config": {"population_size": None}})]
    for answer in answers:
        error = answer.json()["detail"][0]
        assert answer.status_code in (404, 422) and not error["message"].startswith(
            f"{error['field']}:"), error
    assert answers[-1].json()["detail"][0] == {
        "field": "config.population_size", "type": "int_type",
        "message": "a value is required here (input should be a valid integer)"}


def test_malformed_bodies_get_errors_that_say_what_to_fix(database_url):
    """Malformed JSON was reported at field "25" (a character offset); a body without a
    content type got no hint; a list entry's error did not say which entry (issue 31)."""
    with make_client(database_url) as client:
        broken = client.post("/api/v1/runs", content=b'{"config": {"sigma": 0.1,}}',
                             headers={"Content-Type": "application/json"}).json()["detail"]
        untyped = client.post("/api/v1/runs", content=b'{"name": "x"}').json()["detail"]
        entry = client.post("/api/v1/runs", json={"config": {"policy": {
            "hidden_sizes": [64, 0]}}}).json()["detail"]
    assert broken == [{"field": "body", "type": "json_invalid", "message": "malformed JSON at "
                       "character 25: Expecting property name enclosed in double quotes"}]
    assert untyped[0]["field"] == "body" and "Content-Type: application/json" in untyped[0][
        "message"]
    assert entry[0]["field"] == "config.policy.hidden_sizes.1"
    assert entry[0]["message"].startswith("entry 2 of hidden_sizes: ")


def test_a_deleted_newest_runs_id_is_never_given_to_another_run(database_url):
    """Links, compare URLs and notes cite runs by id: SQLite would hand the largest id out
    again once its row was gone (issue 31)."""
    with make_client(database_url) as client:
        first, newest = (client.post("/api/v1/runs", json={"name": n}).json()["id"]
                         for n in ("a", "b"))
        assert client.delete(f"/api/v1/runs/{newest}").status_code == 204
        later = client.post("/api/v1/runs", json={"name": "c"}).json()["id"]
        assert later > newest > first
        assert client.get(f"/api/v1/runs/{newest}").status_code == 404


def test_an_archived_run_leaves_the_default_list_and_keeps_everything_else(database_url):
    with make_client(database_url) as client:
        kept, archived = (client.post("/api/v1/runs", json={"name": n, "group": "arch"}
                                      ).json()["id"] for n in ("kept", "archived"))
        assert client.patch(f"/api/v1/runs/{archived}", json={"archived": True}
                            ).json()["archived"] is True
        listed = {view: [r["id"] for r in client.get("/api/v1/runs", params={
            "group": "arch", **({"archived": view} if view else {})}).json()["items"]]
            for view in (None, "true", "any")}
        shown = client.get(f"/api/v1/runs/{archived}").json()
        bad = client.get("/api/v1/runs", params={"archived": "maybe"})
    assert listed == {None: [kept], "true": [archived], "any": [archived, kept]}
    assert shown["archived"] is True and shown["name"] == "archived"
    assert bad.status_code == 422 and _fields(bad) == ["archived"]


def test_run_control_follows_the_state_machine(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={}).json()["id"]
        assert client.post(f"/api/v1/runs/{run_id}/pause").json()["status"] == "paused"
        assert client.post(f"/api/v1/runs/{run_id}/resume").json()["status"] == "queued"
        assert client.post(f"/api/v1/runs/{run_id}/cancel").json()["status"] == "cancelled"
        refused = client.post(f"/api/v1/runs/{run_id}/resume")
        assert refused.status_code == 409 and _fields(refused) == ["status"]
        clone = client.post(f"/api/v1/runs/{run_id}/clone")
        assert clone.status_code == 201 and clone.json()["status"] == "queued"
        assert clone.json()["config"] == client.get(f"/api/v1/runs/{run_id}").json()["config"]


def test_writes_need_the_token_when_one_is_set(database_url):
    with make_client(database_url, api_token="s3cret") as client:
        assert client.post("/api/v1/runs", json={}).status_code == 401
        wrong = client.post("/api/v1/runs", json={}, headers={"Authorization": "Bearer no"})
        assert wrong.status_code == 401 and _fields(wrong) == ["Authorization"]
        ok = client.post("/api/v1/runs", json={}, headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 201
        assert client.get("/api/v1/runs").status_code == 200
    with make_client(database_url, api_token="s3cret", read_token_required=True) as client:
        assert client.get("/api/v1/runs").status_code == 401
        assert client.get("/api/v1/runs", headers={"Authorization": "Bearer s3cret"}
                          ).status_code == 200
        assert client.get("/api/v1/health").status_code == 200


def test_run_list_stream_announces_new_and_changed_runs(database_url):
    import json
    import threading
    import time

    with make_client(database_url) as client:
        first = client.post("/api/v1/runs", json={"name": "before"}).json()["id"]

        def change_things() -> None:
            time.sleep(0.6)
            client.post("/api/v1/runs", json={"name": "after"})
            time.sleep(0.6)
            client.post(f"/api/v1/runs/{first}/cancel")

        events = []
        worker = threading.Thread(target=change_things)
        with client.stream("GET", "/api/v1/runs-events") as stream:
            worker.start()
            kind = None
            for line in stream.iter_lines():
                if line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: "):
                    events.append((kind, json.loads(line[6:])))
                    if any(k == "run" and d["status"] == "cancelled" for k, d in events):
                        break
        worker.join()
    assert events[0][0] == "ready" and events[0][1]["runs"] == 1
    runs = [d for k, d in events if k == "run"]
    assert runs[0]["name"] == "after" and runs[-1]["id"] == first


def test_cors_origins_are_a_setting(database_url):
    origin = "http://lab.example"
    with make_client(database_url, cors_origins=[origin]) as client:
        allowed = client.get("/api/v1/health", headers={"Origin": origin})
        other = client.get("/api/v1/health", headers={"Origin": "http://elsewhere.example"})
    assert allowed.headers.get("access-control-allow-origin") == origin
    assert "access-control-allow-origin" not in other.headers


def test_an_hne_run_whose_genome_outgrows_its_policy_comes_with_a_warning(database_url):
    paper_sizes = {"encoding": "hyper", "hyper": {"sizing": "explicit"}}  # 32, 128-128, 256
    with make_client(database_url) as client:
        big = client.post("/api/v1/runs", json={"config": paper_sizes}).json()
        auto = client.post("/api/v1/runs", json={"config": {"encoding": "hyper"}}).json()
        wrong = client.post("/api/v1/runs", json={"config": {"encoding": "hyper",
                                                              "hyper": {"z_dim": 8}}})
        listed = {r["id"]: r for r in client.get("/api/v1/runs").json()["items"]}
    assert big["genome_size"] == 54_466 and big["policy_params"] == 4_610
    assert big["compression"] < 1 and big["warnings"][0].startswith("hyper: the genome (54,466")
    assert auto["warnings"] == [] and auto["compression"] >= 4
    assert listed[big["id"]]["warnings"] == big["warnings"]
    assert wrong.status_code == 422 and _fields(wrong) == ["config.hyper.z_dim"], wrong.json()


def test_checking_a_create_body_answers_what_the_run_would_be_and_stores_nothing(database_url):
    paper_sizes = {"encoding": "hyper", "hyper": {"sizing": "explicit"}}
    with make_client(database_url) as client:
        big = client.post("/api/v1/runs-check", json={"config": paper_sizes, "repeats": 3})
        auto = client.post("/api/v1/runs-check", json={"preset": "cartpole-quick",
                                                       "config": {"encoding": "hyper"}}).json()
        bad = client.post("/api/v1/runs-check", json={"config": {"sigma": -1}})
        too_many = client.post("/api/v1/runs-check", json={"repeats": 10**6})
        stored = client.get("/api/v1/runs").json()["total"]
        created = client.post("/api/v1/runs", json={"config": paper_sizes}).json()
    assert big.status_code == 200, big.text
    big = big.json()
    assert (big["runs"], big["genome_size"], big["policy_params"]) == (3, 54_466, 4_610)
    assert big["warnings"] == created["warnings"] and big["warnings"][0].startswith("hyper:")
    assert big["config"] == created["config"]
    assert auto["warnings"] == [] and auto["compression"] >= 4
    assert auto["config"]["population_size"] == 64  # the preset's
    # Where the chunks live: linear H of z 32 → 128 → 128 → 256 spans 32 of each chunk's 256.
    assert (big["chunk_space"]["dimension"], big["chunk_space"]["chunk_size"]) == (32, 256)
    assert big["chunk_space"] == created["chunk_space"] and big["chunk_space"]["linear"]
    assert auto["chunk_space"]["dimension"] == 4
    assert bad.status_code == 422 and _fields(bad) == ["config.sigma"]
    assert too_many.status_code == 422 and _fields(too_many) == ["repeats"]
    assert stored == 0


def test_a_run_whose_initial_policies_ignore_their_inputs_says_so(database_url):
    from backend import crud
    from backend.db import make_engine, session_factory
    from worker.evolution.reports import InitialPolicies, LayerProbe

    def layer(name, correlation, pre):
        return LayerProbe(name=name, chunk_correlation=correlation, mean_abs_preactivation=pre)

    collapsed = InitialPolicies(policies=12, observations=32, chunk_size=256, layers=[
        layer("conv1", 0.49, 0.3), layer("dense", 0.5, 7.9), layer("out", None, 40.0)],
        single_action=12, distinct_actions=1, output_ratio=0.01)
    healthy = collapsed.model_copy(update={"layers": [layer("fc1", 0.01, 0.4),
                                                      layer("out", 0.0, 9.0)],
                                           "single_action": 4})
    with make_client(database_url) as client:
        relu = client.post("/api/v1/runs", json={"config": {
            "encoding": "hyper", "hyper": {"form": "relu"}}}).json()
        fine = client.post("/api/v1/runs", json={"config": {}}).json()
        sessions = session_factory(make_engine(database_url))
        for run_id, probe in ((relu["id"], collapsed), (fine["id"], healthy)):
            with sessions() as session:
                crud.init_state(session, run_id, {"generation": 0, "phase": "evaluate",
                                                  "population": []},
                                initial_policies=probe.model_dump(mode="json"))
        relu, fine = (client.get(f"/api/v1/runs/{r['id']}").json() for r in (relu, fine))
    said = [w.split(":")[0] for w in relu["warnings"]]
    assert said == ["initial_policies"] * 3, relu["warnings"]
    assert "conv1, dense" in relu["warnings"][0] and "'linear'" in relu["warnings"][0]
    assert "dense" in relu["warnings"][1] and "out" not in relu["warnings"][1]  # logits: any size
    assert relu["warnings"][2].startswith("initial_policies: 12 of 12")
    assert relu["initial_policies"] == collapsed.model_dump(mode="json")
    assert fine["warnings"] == [] and fine["initial_policies"]["single_action"] == 4
    assert fine["chunk_space"] is None  # the direct encoding generates nothing


def test_a_check_warns_when_validation_would_eat_most_of_a_generation(database_url):
    heavy = {"config": {"population_size": 64, "elite_candidates": 10,
                        "validation_episodes": 30}}
    with make_client(database_url) as client:
        answer = client.post("/api/v1/runs-check", json=heavy).json()
        sized = client.post("/api/v1/runs-check", json={"config": {"population_size": 64}}).json()
    assert answer["estimate"]["validation_share"] > 0.5
    assert [w for w in answer["warnings"] if w.startswith("validation_episodes: validation")]
    assert sized["warnings"] == [] and sized["estimate"]["validation_share"] < 0.5
    assert sized["config"]["elite_candidates"] == 3  # round(sqrt(64) / 3)


def test_cross_field_errors_name_their_fields_and_carry_no_pydantic_prefix(database_url):
    bodies = {"config.truncation": {"population_size": 4, "truncation": 5},
              "config.elite_candidates": {"population_size": 64, "elite_candidates": 999},
              "config.env.sticky_actions": {"env": {"id": "CartPole-v1",
                                                    "sticky_actions": True}},
              "config.policy.kind": {"policy": {"kind": "nature_cnn"}}}
    with make_client(database_url) as client:
        for field, config in bodies.items():
            for path in ("/api/v1/runs", "/api/v1/runs-check"):
                response = client.post(path, json={"config": config})
                assert response.status_code == 422, (path, response.text)
                detail = response.json()["detail"]
                assert [d["field"] for d in detail] == [field], detail
                assert not detail[0]["message"].startswith("Value error")
        assert client.get("/api/v1/runs").json()["total"] == 0
