"""bench/selection_bias.py on a real study state: the bias table pairs each test with the
validation mean of the same generation's elite, and the before/after table computes the after
verdict exactly as the compare endpoint does from the tests stored in the state."""

from __future__ import annotations

import lzma
import sqlite3

import pytest
from selection_bias import before_after, bias_table
from study import STUDIES, group_name

from tests.backend.factories import compared, evolve_into, make_client, tiny_config

CARTPOLE = STUDIES["classic"][0]  # "CartPole-v1": its groups, its 100 test episodes


def test_the_tables_read_the_tests_a_state_holds_as_the_compare_endpoint_scored_them(
        tmp_path):
    database = tmp_path / "hne.db"
    groups = [group_name(CARTPOLE, m) for m in ("DNE", "RS")]
    with make_client(f"sqlite:///{database}") as client:
        for group, algorithm, seeds in ((groups[0], "ga", (1, 2)), (groups[1], "rs", (3, 4))):
            for seed in seeds:
                config = tiny_config(seed=seed, algorithm=algorithm, test_episodes=2)
                run_id = client.post("/api/v1/runs", json={"config": config, "group": group}
                                     ).json()["id"]
                evolve_into(client.app.state.sessions, run_id)
        body = compared(client, {"groups": groups, "test_episodes": 100})
        runs = {r["id"]: r for r in client.get("/api/v1/runs").json()["items"]}
        last = {i: client.get(f"/api/v1/runs/{i}/elites").json()[-1]["validation_mean"]
                for i in runs}
    copy = tmp_path / "copy.db"
    with sqlite3.connect(database) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    state = tmp_path / "cartpole-state.db.xz"
    state.write_bytes(lzma.compress(copy.read_bytes()))

    _, rows = bias_table([state])
    finals = body["final_scores"]
    shown = {(row[1], row[3]): row for row in rows}
    assert set(shown) == {(kind, g) for kind in ("final", "budget") for g in groups}
    for group in groups:
        tested = finals["runs"][group]
        budget = shown[("budget", group)]
        assert budget[4] == 2
        bias = sum(r["bias"] for r in tested) / 2
        assert float(budget[7].replace(",", "")) == pytest.approx(bias, abs=0.051)
        final = shown[("final", group)]
        expected = sum(last[r["run"]] - runs[r["run"]]["test_score"] for r in tested) / 2
        assert float(final[7].replace(",", "")) == pytest.approx(expected, abs=0.051)

    text = before_after([state])
    [pair] = finals["pairs"]
    row = next(line for line in text.splitlines() if line.startswith("| CartPole-v1 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "DNE vs RS"
    assert float(cells[8].replace(",", "")) == pytest.approx(pair["difference"], abs=0.051)
    assert float(cells[9]) == pytest.approx(pair["p_adjusted"], rel=1e-2)
