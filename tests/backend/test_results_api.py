"""Generations, elites, weight statistics and compare through the API, on SQLite and Postgres."""

from __future__ import annotations

import csv
import io
import json
import threading
import time
from pathlib import Path

import pytest
import torch
from safetensors.torch import load
from sqlalchemy.exc import IntegrityError

from backend import crud
from backend.schemas import ReplayCreate
from tests.backend.factories import compared, evolve_into, make_client, tiny_config
from worker.evolution.decoding import Decoder
from worker.evolution.elite_file import load_elite
from worker.evolution.encoding import build_encoding
from worker.evolution.evaluation import Evaluator


def _run_with_results(client, config: dict, **body) -> tuple[int, list]:
    run_id = client.post("/api/v1/runs", json={"config": config, **body}).json()["id"]
    return run_id, evolve_into(client.app.state.sessions, run_id)


def test_generations_are_stored_and_served_as_the_engine_reported_them(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config(max_generations=4))
        run = client.get(f"/api/v1/runs/{run_id}").json()
        assert run["status"] == "completed" and run["generations_done"] == 4
        assert run["frames_total"] == reports[-1].frames_total
        assert run["best_score"] == max(r.elite_validation_mean for r in reports)
        body = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,fitness,"
                          "elite_validation_mean,frames_total").json()
        assert body["total"] == 4 and not body["downsampled"]
        assert [g["fitness"] for g in body["items"]] == [r.fitness for r in reports]
        assert [g["elite_validation_mean"] for g in body["items"]] == [
            r.elite_validation_mean for r in reports]
        since = client.get(f"/api/v1/runs/{run_id}/generations?since=1").json()
        assert [g["index"] for g in since["items"]] == [2, 3]
        assert "fitness" not in since["items"][0]  # arrays only when asked for


def test_a_repeated_gather_of_a_stored_phase_counts_nothing_twice(database_url):
    from backend import crud

    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config())
        with client.app.state.sessions() as session:  # a late duplicate of generation 1's
            assert not crud.advance_run(session, run_id, 1, "validate", {"generation": 2,
                                        "phase": "evaluate"}, reports[1])
        assert client.get(f"/api/v1/runs/{run_id}/generations").json()["total"] == 3
        assert len(client.get(f"/api/v1/runs/{run_id}/elites").json()) == 3


def test_a_duplicate_gather_that_read_the_phase_before_the_first_committed_counts_nothing(
        database_url, monkeypatch):
    """SQLite takes no row lock: two gathers of one phase on two workers both passed the
    phase check, and the second's rows met the first's unique keys at an autoflush, which
    raised instead of dropping the duplicate (seen once in `make test`)."""
    from backend import crud
    from backend.crud import progress

    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config())
        with client.app.state.sessions() as session:
            still = progress.run_phase(session, run_id)._replace(generation=1, phase="validate")
            read = [still]
            real = progress.run_phase  # the duplicate's first read: still in generation 1's
            monkeypatch.setattr(progress, "run_phase",  # validation; later ones as they are
                                lambda *a: read.pop() if read else real(*a))
            assert not crud.advance_run(session, run_id, 1, "validate", {"generation": 2,
                                        "phase": "evaluate"}, reports[1])
        # A violation while the run is still in the phase is no duplicate: it is raised.
        with client.app.state.sessions() as session:
            monkeypatch.setattr(progress, "run_phase", lambda *_: still)
            with pytest.raises(IntegrityError):
                crud.advance_run(session, run_id, 1, "validate", {"generation": 2,
                                 "phase": "evaluate"}, reports[1])
        monkeypatch.undo()
        run = client.get(f"/api/v1/runs/{run_id}").json()
        assert client.get(f"/api/v1/runs/{run_id}/generations").json()["total"] == 3
    assert run["status"] == "completed" and run["generations_done"] == 3


def test_long_runs_are_downsampled_keeping_the_first_and_last(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(max_generations=9))
        body = client.get(f"/api/v1/runs/{run_id}/generations?max_points=4").json()
    assert body["downsampled"] and body["total"] == 9
    indices = [g["index"] for g in body["items"]]
    assert indices[0] == 0 and indices[-1] == 8 and len(indices) <= 4


def test_a_thinned_curve_keeps_every_buckets_lowest_and_highest_elite(database_url):
    """Thinning every k-th generation could drop the one where the elite jumped (issue 31):
    each bucket keeps its extremes and its last generation."""
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(max_generations=12))
        every = client.get(f"/api/v1/runs/{run_id}/generations").json()["items"]
        thin = client.get(f"/api/v1/runs/{run_id}/generations?max_points=7").json()
    scores = {g["index"]: g["elite_validation_mean"] for g in every}
    kept = [g["index"] for g in thin["items"]]
    assert thin["downsampled"] and len(kept) <= 7 and kept == sorted(kept)
    # 7 points: 2 buckets of 6 generations, each keeping its lowest, highest and last.
    for bucket in (range(0, 6), range(6, 12)):
        low = min(bucket, key=lambda i: (scores[i], i))
        high = min(bucket, key=lambda i: (-scores[i], i))
        assert {low, high, bucket[-1]} <= set(kept), (bucket, kept, scores)
    assert kept[0] == 0 and kept[-1] == 11


def test_unknown_generation_field_names_the_field(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(max_generations=1))
        response = client.get(f"/api/v1/runs/{run_id}/generations?fields=index,colour")
    assert response.status_code == 422 and response.json()["detail"][0]["field"] == "fields"


def test_csv_export_has_one_row_per_generation(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config())
        text = client.get(f"/api/v1/runs/{run_id}/generations.csv?fields=index,"
                          "frames_total,fitness_max").text
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [int(r["index"]) for r in rows] == [0, 1, 2]
    assert [float(r["fitness_max"]) for r in rows] == [r.summary.max for r in reports]


def test_csv_export_gives_every_summary_statistic_its_own_number_column(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config(encoding="hyper"))
        text = client.get(f"/api/v1/runs/{run_id}/generations.csv").text
    rows = list(csv.DictReader(io.StringIO(text)))
    for row, report in zip(rows, reports, strict=True):
        for key, value in report.summary.model_dump().items():
            assert float(row[f"summary.{key}"]) == value
        assert {k for k in row if k.startswith("layer_scales.")} == {
            f"layer_scales.{name}" for name in report.layer_scales}
    assert "summary" not in rows[0]


def test_downloaded_elite_replays_to_its_recorded_returns(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config())
        elites = client.get(f"/api/v1/runs/{run_id}/elites").json()
        assert [e["generation"] for e in elites] == [0, 1, 2]
        text = client.get(f"/api/v1/runs/{run_id}/elites/2").text
        assert client.get(f"/api/v1/runs/{run_id}/elites/latest").text == text
        assert client.get(f"/api/v1/runs/{run_id}/elites/7").status_code == 404
    document = load_elite(text)
    assert document.genome == reports[-1].elite
    result = Evaluator(document.config).evaluate([document.genome_object()],
                                                 [document.validation.seeds])
    assert result.returns[0] == document.validation.returns == reports[-1].elite_validation_returns


README = Path(__file__).resolve().parents[2] / "README.md"


def _readme_snippet(name: str) -> str:
    text = README.read_text()
    block = text.split(f"<!-- snippet:{name} -->", 1)[1].split(f"<!-- /snippet:{name} -->")[0]
    return block.split("```python", 1)[1].split("```", 1)[0]


def test_the_readmes_lines_play_a_downloaded_elite_in_plain_torch_as_it_was_recorded(
        database_url, tmp_path):
    with make_client(database_url) as client:
        # Uncapped: the README's loop plays gymnasium's CartPole-v1 as it is made.
        run_id, _ = _run_with_results(client, tiny_config(max_generations=2,
                                                          env={"id": "CartPole-v1"}))
        document = load_elite(client.get(f"/api/v1/runs/{run_id}/elites/1").text)
        raw = client.get(f"/api/v1/runs/{run_id}/elites/1/weights.safetensors").content
    path = tmp_path / "elite.safetensors"
    path.write_bytes(raw)
    code = _readme_snippet("play-elite")
    assert 'path = "run-1-gen-29.safetensors"' in code
    scope: dict = {}
    exec(code.replace('"run-1-gen-29.safetensors"', f'"{path}"'), scope)
    assert [recorded for _, recorded in scope["played"]] == document.validation.returns
    assert all(total == recorded for total, recorded in scope["played"]), scope["played"]
    assert len(scope["played"]) == len(document.validation.seeds) > 0


def _metadata(raw: bytes) -> dict:
    import struct

    size = struct.unpack("<Q", raw[:8])[0]
    return json.loads(raw[8:8 + size])["__metadata__"]


def test_the_latest_elites_weights_and_document_download_under_file_names(database_url):
    """``…/elites/latest/weights.safetensors`` answered 422 while ``…/elites/latest`` worked,
    and the document had no file name for ``curl -OJ`` (issue 31)."""
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(max_generations=2))
        latest = client.get(f"/api/v1/runs/{run_id}/elites/latest/weights.safetensors")
        one = client.get(f"/api/v1/runs/{run_id}/elites/1/weights.safetensors")
        document = client.get(f"/api/v1/runs/{run_id}/elites/latest")
    assert latest.status_code == 200
    # The same tensors and metadata (safetensors writes its metadata in a hash map's order).
    tensors = [load(r.content) for r in (latest, one)]
    assert tensors[0].keys() == tensors[1].keys()
    assert all(torch.equal(tensors[0][k], tensors[1][k]) for k in tensors[0])
    assert _metadata(latest.content) == _metadata(one.content)
    assert json.loads(_metadata(one.content)["validation_returns"]) == load_elite(
        document.text).validation.returns
    assert document.headers["content-disposition"] == (
        f'attachment; filename="run-{run_id}-gen-1-elite.json"')


def test_downloaded_weights_are_the_decoded_policy_in_pytorchs_layout(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(encoding="hyper"))
        document = load_elite(client.get(f"/api/v1/runs/{run_id}/elites/1").text)
        response = client.get(f"/api/v1/runs/{run_id}/elites/1/weights.safetensors")
    tensors = load(response.content)
    encoding = build_encoding(document.config)
    params = Decoder(encoding).policy_params([document.genome_object()])[0]
    w0, b0, _ = encoding.architecture.offsets()[0]  # fc1: 4 inputs, 64 outputs
    assert tensors["0.weight"].shape == (64, 4)  # torch.nn.Linear's (out, in)
    assert torch.equal(tensors["0.weight"], params[w0:b0].reshape(4, 64).T)
    assert set(tensors) == {f"{i}.{part}" for i in (0, 2, 4) for part in ("weight", "bias")}


def test_weight_statistics_per_generation_with_the_direct_init_reference(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config(encoding="hyper"))
        stats = client.get(f"/api/v1/runs/{run_id}/weight-stats?generation=1").json()
    kinds = {(s["kind"], s["name"]) for s in stats}
    assert {("policy", "fc1"), ("genome", "H"), ("genome", "z"), ("direct_init", "fc1")} <= kinds
    assert {s["generation"] for s in stats if s["kind"] == "policy"} == {1}
    fc2 = next(s for s in stats if s["kind"] == "policy" and s["name"] == "fc2")
    assert fc2["stats"] == reports[1].weight_stats[1].model_dump()


def test_compare_two_groups_gives_bands_and_a_significance_test(database_url):
    with make_client(database_url) as client:
        for group, algorithm in (("ga", "ga"), ("rs", "rs")):
            for seed in (1, 2, 3):
                _run_with_results(client, tiny_config(seed=seed, algorithm=algorithm),
                                  group=group)
        body = compared(client, {"groups": ["ga", "rs"], "points": 20})
        unknown = client.post("/api/v1/compare", json={"groups": ["nope"]})
        empty = client.post("/api/v1/compare", json={})
    assert set(body["curves"]["groups"]) == {"ga", "rs"}
    assert body["final_scores"]["pairs"][0]["test"] == "welch"
    assert len(body["groups"]["ga"]) == 3
    json.dumps(body, allow_nan=False)
    assert unknown.status_code == 404 and unknown.json()["detail"][0]["field"] == "groups"
    assert empty.status_code == 422


def test_compare_scores_every_run_at_one_budget_with_adjusted_tests_and_equivalence(
        database_url):
    with make_client(database_url) as client:
        for group, algorithm in (("ga", "ga"), ("rs", "rs")):
            for seed in (1, 2, 3):
                _run_with_results(client, tiny_config(seed=seed, algorithm=algorithm,
                                                      test_episodes=2), group=group)
        first = client.post("/api/v1/compare", json={"groups": ["ga", "rs"]}).json()
        body = compared(client, {
            "groups": ["ga", "rs"], "margin": 10, "margin_unit": "percent",
            "reference": "ga", "plan_effect": 5.0})
        no_reference = client.post("/api/v1/compare", json={
            "groups": ["ga", "rs"], "margin": 10, "margin_unit": "percent"})
        wrong_reference = client.post("/api/v1/compare", json={
            "groups": ["ga", "rs"], "margin": 10, "margin_unit": "percent", "reference": "x"})
        too_early = client.post("/api/v1/compare", json={"groups": ["ga"], "at_frames": 1})
        bad_margin = client.post("/api/v1/compare", json={"groups": ["ga"], "margin": -1})
        tests = {r["run"]: client.get(f"/api/v1/runs/{r['run']}/tests").json()
                 for rs in body["final_scores"]["runs"].values() for r in rs}
        longest = max(r["final_frames"] for rs in body["final_scores"]["runs"].values()
                      for r in rs)
        at_the_end = compared(client, {"groups": ["ga"], "at_frames": longest})
        final_tests = [client.get(f"/api/v1/runs/{r['run']}").json()["test_score"]
                       for r in at_the_end["final_scores"]["runs"]["ga"]]
    # The first answer asked for every run's test and gave no verdict meanwhile.
    assert first["final_scores"]["ready"] is False and "pairs" not in first["final_scores"]
    assert sorted(first["final_scores"]["pending"]) == sorted(tests)
    assert "6 tests pending" in first["final_scores"]["frames_note"]
    finals = body["final_scores"]
    # The runs' configs test on 2 episodes: so is each run tested at the budget.
    assert finals["ready"] and finals["pending"] == [] and finals["test_episodes"] == 2
    per_seed = finals["runs"]
    assert [r["seed"] for r in per_seed["ga"]] == [1, 2, 3]
    assert all(r["frames"] <= finals["at_frames"] * 1.05 for rs in per_seed.values() for r in rs)
    scores = [r["score"] for r in per_seed["ga"]]  # the scores the table summarises
    assert sum(scores) / 3 == pytest.approx(finals["groups"]["ga"]["mean"], rel=1e-12)
    # Every score is the mean of the one stored test of the scored generation's elite; the
    # validation mean beside it is kept, with the difference, as the bias.
    assert finals["score"] == "test"
    for r in (r for rs in per_seed.values() for r in rs):
        [test] = tests[r["run"]]
        assert (test["generation"], test["episodes"], test["status"]) == (
            r["generation"], 2, "completed")
        assert r["score"] == pytest.approx(sum(test["returns"]) / 2, rel=1e-12)
        assert test["validation_mean"] == r["validation"]
        assert r["bias"] == pytest.approx(r["validation"] - r["score"])
    assert set(finals["bias"]) == {"ga", "rs"} and finals["bias"]["ga"]["n"] == 3
    # At the longest run's frames every run is scored by a test of its last generation (on
    # seeds of its own, not the final test's), and every run still has its final test.
    ends = at_the_end["final_scores"]["runs"]["ga"]
    assert all(r["frames"] == r["final_frames"] for r in ends)
    assert all(isinstance(score, float) for score in final_tests)
    pair = finals["pairs"][0]
    assert pair["p_adjusted"] == pair["p_value"]  # one pair: Holm changes nothing
    assert pair["equivalence"]["margin"] == pytest.approx(
        0.1 * abs(finals["groups"]["ga"]["mean"]))
    assert pair["verdict"] in ("a>b", "a<b", "equivalent", "both", "inconclusive")
    assert pair["detectable_d"] > 3  # three seeds see only very large differences
    assert finals["ci_method"] == "t" and body["curves"]["ci_method"] == "t"
    assert set(body["aggregates"]["per_environment"]) == {"CartPole-v1"}
    assert body["aggregates"]["across_environments"] is None
    assert body["aggregates"]["atari5"] is None  # no Atari-5 game here
    json.dumps(body, allow_nan=False)
    for response, field in ((no_reference, "reference"), (wrong_reference, "reference"),
                            (too_early, "at_frames"), (bad_margin, "margin")):
        assert response.status_code == 422, response.json()
        assert response.json()["detail"][0]["field"] == field, response.json()


def test_compare_by_method_regroups_the_chosen_runs_by_algorithm_and_encoding(database_url):
    with make_client(database_url) as client:
        ids = [_run_with_results(client, tiny_config(seed=seed, algorithm=algorithm,
                                                     encoding=encoding), group="mixed")[0]
               for seed, algorithm, encoding in ((1, "ga", "direct"), (2, "ga", "hyper"),
                                                 (3, "rs", "direct"), (4, "ga", "direct"))]
        body = client.post("/api/v1/compare", json={"groups": ["mixed"], "runs": [ids[1]],
                                                    "by": "method"}).json()
        bad = client.post("/api/v1/compare", json={"groups": ["mixed"], "by": "seed"})
    # Each run once, whichever way it was chosen; labels in order.
    assert body["groups"] == {"GA-DNE": [ids[0], ids[3]], "GA-HNE": [ids[1]], "RS": [ids[2]]}
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "by"


def test_a_clone_is_marked_a_repeat_and_compare_counts_a_config_and_seed_once(database_url):
    with make_client(database_url) as client:
        first, second = (_run_with_results(client, tiny_config(seed=seed), group="ga")[0]
                         for seed in (1, 2))
        clone = client.post(f"/api/v1/runs/{first}/clone").json()
        evolve_into(client.app.state.sessions, clone["id"])
        clone_of_clone = client.post(f"/api/v1/runs/{clone['id']}/clone").json()
        for seed in (3, 4):
            _run_with_results(client, tiny_config(seed=seed, algorithm="rs"), group="rs")
        body = compared(client, {"groups": ["ga", "rs"]})
        listed = client.get(f"/api/v1/runs/{second}").json()
    assert clone["repeat_of"] == first and clone_of_clone["repeat_of"] == first
    assert listed["repeat_of"] is None
    assert body["groups"]["ga"] == [first, second]  # the clone is the same sample again
    # The clone of the clone, not run yet, is left out as well: it repeats the first run.
    assert body["repeats"] == [{"group": "ga", "run": clone["id"], "repeats": first},
                               {"group": "ga", "run": clone_of_clone["id"], "repeats": first}]
    assert f"run {clone['id']} repeats run {first}" in body["repeats_note"]
    assert body["final_scores"]["groups"]["ga"]["n"] == 2


def test_runs_whose_curves_share_no_frames_still_get_their_final_scores_compared(
        database_url):
    with make_client(database_url) as client:
        for group, seeds in (("a", (1, 2)), ("b", (3, 4))):
            for seed in seeds:  # one generation each: single points at different frames
                _run_with_results(client, tiny_config(seed=seed, max_generations=1),
                                  group=group)
        body = compared(client, {"groups": ["a", "b"]})
    assert body["curves"] is None and "range" in body["curves_note"]
    assert body["final_scores"]["pairs"][0]["a"] == "a"


def test_run_stream_delivers_every_generation_in_order_as_it_is_stored(database_url):
    with make_client(database_url) as client:
        run_id = client.post("/api/v1/runs", json={"config": tiny_config(max_generations=5)}
                             ).json()["id"]

        def store_slowly() -> None:
            evolve_into(client.app.state.sessions, run_id, pace_s=0.15)

        writer = threading.Thread(target=store_slowly)
        events = []
        with client.stream("GET", f"/api/v1/runs/{run_id}/events") as stream:
            writer.start()
            event = None
            for line in stream.iter_lines():
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: "):
                    events.append((event, json.loads(line[6:])))
                    if event == "end":
                        break
        writer.join()
    generations = [data["index"] for kind, data in events if kind == "generation"]
    assert generations == [0, 1, 2, 3, 4]
    statuses = [data["status"] for kind, data in events if kind == "status"]
    assert statuses[0] == "queued" and statuses[-1] == "completed"
    assert events[-1][0] == "end"


def test_stream_of_an_unknown_run_is_a_404(database_url):
    with make_client(database_url) as client:
        assert client.get("/api/v1/runs/12345/events").status_code == 404


def _wait_for(client, replay_id: int) -> dict:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        body = client.get(f"/api/v1/replays/{replay_id}").json()
        if body["status"] in ("completed", "failed"):
            return body
        time.sleep(0.05)
    raise AssertionError("replay did not finish")


def test_replay_of_a_runs_elite_reproduces_its_recorded_returns(database_url):
    with make_client(database_url) as client:
        run_id, reports = _run_with_results(client, tiny_config())
        accepted = client.post("/api/v1/replays", json={"run_id": run_id, "generation": 1})
        assert accepted.status_code == 202, accepted.text
        done = _wait_for(client, accepted.json()["id"])
    assert done["status"] == "completed" and done["matches_recorded"] is True
    assert done["returns"] == reports[1].elite_validation_returns
    assert done["generation"] == 1  # the result says which elite it replayed


def test_a_finished_replay_serves_its_first_episode_as_a_gif(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config())
        accepted = client.post("/api/v1/replays", json={"run_id": run_id, "episodes": 2})
        done = _wait_for(client, accepted.json()["id"])
        assert done["video_url"] == f"/api/v1/replays/{done['id']}/video.gif"
        assert done["video_frames"] > 1
        video = client.get(done["video_url"])
        missing = client.get("/api/v1/replays/999/video.gif")
    assert video.status_code == 200 and video.headers["content-type"] == "image/gif"
    assert video.content[:6] == b"GIF89a"
    assert missing.status_code == 404 and missing.json()["detail"][0]["field"] == "replay_id"


def test_uploaded_elite_replays_on_chosen_seeds(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config())
        document = client.get(f"/api/v1/runs/{run_id}/elites/latest").json()
        accepted = client.post("/api/v1/replays", json={"elite": document, "seeds": [5, 6]})
        done = _wait_for(client, accepted.json()["id"])
    assert done["status"] == "completed" and len(done["returns"]) == 2
    assert done["matches_recorded"] is None and done["frames"] > 0


def test_a_replay_is_rescued_only_from_its_own_player_and_fails_once_rescued_too_often(
        database_url):
    """The reconciler's rescue of a dead worker's replay (worker.reconciling): conditional on
    the player, so that a replay that finished, or was rescued already, is not played again;
    and a late player's outcome never overwrites its successor's."""
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config())
        done = _wait_for(client, client.post("/api/v1/replays", json={
            "run_id": run_id, "episodes": 2}).json()["id"])
        with client.app.state.sessions() as session:
            replay_id = crud.create_replay(session, ReplayCreate(run_id=run_id, episodes=1),
                                           client.app.state.settings, lambda *_: None).id

            def rescue(player: str):
                return crud.rescue_replay(session, replay_id, player, 2, f"{player} died")

            own_id = crud.create_replay(session, ReplayCreate(run_id=run_id, episodes=1),
                                        client.app.state.settings, lambda *_: None).id
            assert crud.start_replay(session, own_id) is not None  # as the API plays one
            assert crud.start_replay(session, replay_id, "w1") is not None
            assert crud.start_replay(session, replay_id, "w2") is None  # started already
            played = crud.played_replays(session)  # the API's own has no player: not listed
            outcomes = [rescue("w2"), rescue("w1"), rescue("w1")]
            crud.start_replay(session, replay_id, "w2")
            late = crud.finish_replay(session, replay_id, player="w1", error="late")
            outcomes += [rescue("w2")]
            crud.start_replay(session, replay_id, "w3")
            outcomes += [rescue("w3"), rescue("w3")]
            kept_done = crud.rescue_replay(session, done["id"], "w1", 2, "w1 died")
        kept = client.get(f"/api/v1/replays/{done['id']}").json()
        failed = client.get(f"/api/v1/replays/{replay_id}").json()
    assert [(i, player) for i, player, _ in played] == [(replay_id, "w1")]
    assert outcomes == [None, "queued", None, "queued", "failed", None]
    assert late is False and kept_done is None and kept == done
    assert failed["status"] == "failed" and failed["returns"] is None
    assert failed["error"] == "given up after 2 rescues: w3 died"


def test_malformed_uploads_are_refused_naming_the_field(database_url):
    with make_client(database_url, max_replay_episodes=5) as client:
        run_id, _ = _run_with_results(client, tiny_config())
        document = client.get(f"/api/v1/runs/{run_id}/elites/latest").json()
        post = lambda body: client.post("/api/v1/replays", json=body)  # noqa: E731
        broken = {**document, "genome": {**document["genome"], "init_seed": -4}}
        assert post({"elite": broken}).json()["detail"][0]["field"] == "genome.init_seed"
        wrong = {**document, "format": "zip"}
        assert post({"elite": wrong}).json()["detail"][0]["field"] == "elite.format"
        bad_config = {**document, "config": {**document["config"], "sigma": -1}}
        assert post({"elite": bad_config}).json()["detail"][0]["field"] == "elite.config.sigma"
        assert post({}).json()["detail"][0]["field"] == "elite"
        too_many = post({"run_id": run_id, "seeds": list(range(6))})
        assert too_many.status_code == 422 and too_many.json()["detail"][0]["field"] == \
            "episodes"
        assert client.get("/api/v1/replays/77").status_code == 404


def test_a_downloaded_elite_says_how_much_its_genome_compresses_the_policy(database_url):
    with make_client(database_url) as client:
        run_id, _ = _run_with_results(client, tiny_config(encoding="hyper"))
        run = client.get(f"/api/v1/runs/{run_id}").json()
        document = client.get(f"/api/v1/runs/{run_id}/elites/latest").json()
    assert (document["genome_size"], document["policy_params"]) == (run["genome_size"],
                                                                    run["policy_params"])
    assert document["policy_params"] / document["genome_size"] >= 4


def test_the_cost_estimate_is_timed_by_the_speed_measured_on_stored_runs(database_url):
    body = {"config": {"env": {"id": "CartPole-v1"}, "population_size": 64, "max_frames": 10**6}}
    with make_client(database_url) as client:
        before = client.post("/api/v1/runs-check", json=body).json()["estimate"]
        _, reports = _run_with_results(client, tiny_config())
        after = client.post("/api/v1/runs-check", json=body).json()["estimate"]
        created = client.post("/api/v1/runs", json=body).json()
        shared = client.post("/api/v1/runs-check", json={**body, "repeats": 3}).json()[
            "estimate"]
    assert before["frames_per_second"] is None and before["total_wall_s"] is None
    # The run just created and this request's two other seeds share the one worker.
    assert shared["sharing_runs"] == after["sharing_runs"] + 1 + 2
    assert created["estimate"]["sharing_runs"] == after["sharing_runs"]
    assert shared["generation_wall_s"] == pytest.approx(
        after["generation_wall_s"] * (shared["sharing_runs"] + 1) / (after["sharing_runs"] + 1))
    frames = sum(r.frames_generation for r in reports)
    wall = sum(r.evaluation_wall_s + r.validation_wall_s for r in reports)
    assert after["frames_per_second"] == pytest.approx(frames / wall)
    assert after["workers"] == 1  # no queue here: one worker is assumed
    assert after["generation_wall_s"] == pytest.approx(after["generation_frames"] / (frames / wall))
    assert created["estimate"]["generation_frames"] == after["generation_frames"]
    assert (created["config"]["elite_candidates"], created["config"]["validation_episodes"]) == (
        after["elite_candidates"], after["validation_episodes"])  # stored as resolved
