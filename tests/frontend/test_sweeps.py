"""Sweeps in a real Chromium against the real system (`hne up`): one made on the form runs to
its end and its page shows every point with its interval, the parcoords view and the score
against each field; its runs replay like any others; cancelling one on its page cancels its
runs, waiting ones included."""

from __future__ import annotations

from pathlib import Path

from harness.processes import wait_for

HERE = Path(__file__).parent

QUICK = {"population_size": 16, "elite_candidates": 3, "validation_episodes": 5,
         "max_generations": 2}


def _sweep_finished(system, sweep_id: int, timeout: float = 600) -> dict:
    """The sweep once it has ended and the tests that score its runs have landed (its best
    point waits for them)."""
    return wait_for(lambda: (s := system.api.get(f"/sweeps/{sweep_id}").json())["status"]
                    in ("completed", "cancelled") and not s["scoring"]["pending"] and s,
                    timeout=timeout, what=f"sweep {sweep_id} ended with its tests landed")


def test_a_sweep_made_on_the_form_ends_with_every_point_and_its_interval_on_its_page(
        browser, system):
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    for field, value in QUICK.items():
        page.fill(f"[data-field='config.{field}'] input", str(value))
    page.fill("#run-name", "form sweep")
    page.fill("#sweep-fields", "sigma=0.02,0.1\ntruncation=3,4")
    page.fill("#sweep-seeds", "2")
    page.wait_for_function("() => document.getElementById('sweep-check')?.textContent"
                           ".includes('4 points × seeds = 8 runs')", timeout=30_000)
    assert page.inner_text("#submit-run") == "Start sweep"
    page.click("#submit-run")
    page.wait_for_function("() => /^#\\/sweeps\\/\\d+$/.test(location.hash)", timeout=30_000)
    sweep_id = int(page.evaluate("() => location.hash.split('/')[2]"))
    done = _sweep_finished(system, sweep_id)
    assert done["status"] == "completed" and done["runs"] == {"completed": 8}
    # The page follows the sweep live: it was opened before its runs had ended.
    page.wait_for_function("() => document.getElementById('sweep-status').textContent"
                           " === 'completed' && document.querySelectorAll("
                           "'#sweep-points tbody tr').length === 4 && [...document"
                           ".querySelectorAll('.point-ci')].every(td => td.textContent"
                           ".startsWith('['))", timeout=30_000)
    rows = page.locator("#sweep-points tbody tr")
    for i, point in enumerate(done["points"]):
        cells = rows.nth(i).locator("td").all_inner_texts()
        assert cells[1:3] == [str(point["values"]["sigma"]), str(point["values"]["truncation"])]
        assert cells[3] == "2 / 2"
        assert page.evaluate(f"() => document.querySelectorAll('#sweep-points tbody tr')[{i}]"
                             ".querySelectorAll('.point-run').length") == 2
    best = done["points"][done["best"]["index"]]
    page.wait_for_selector("#sweep-points tr.best")  # drawn once the page read the tests
    assert rows.nth(best["index"]).get_attribute("class") == "best"
    assert "winner's curse" in page.inner_text("#sweep-best")
    parcoords = page.evaluate("() => { const t = document.getElementById('sweep-parcoords')"
                              ".data[0]; return [t.type, t.dimensions.map(d => d.label),"
                              " t.dimensions[2].values]; }")
    assert parcoords[0] == "parcoords"
    assert parcoords[1] == ["sigma", "truncation", "mean score"]
    assert parcoords[2] == [p["mean"] for p in done["points"]]
    for field in ("sigma", "truncation"):
        means = page.evaluate(f"() => document.querySelector(\".sweep-field[data-field='{field}']"
                              "\").data[1].y")
        assert means == [p["mean"] for p in done["points"]]
    browser.screenshot("sweep")
    # Its runs are ordinary runs: one replays to the returns it recorded.
    run_id = done["points"][0]["runs"][0]["id"]
    replay = system.api.post("/replays", json={"run_id": run_id}).json()
    replayed = wait_for(lambda: (r := system.api.get(f"/replays/{replay['id']}").json())[
        "status"] in ("completed", "failed") and r, timeout=120)
    assert replayed["status"] == "completed" and replayed["matches_recorded"] is True
    browser.assert_no_console_errors()


def test_cancelling_a_sweep_on_its_page_cancels_its_runs_waiting_ones_too(browser, system):
    created = system.api.post("/sweeps", json={
        "preset": "cartpole-quick", "config": {**QUICK, "max_generations": 200},
        "fields": [{"field": "sigma", "values": [0.02, 0.05, 0.1]}], "seeds": 2,
        "parallel": 1, "name": "to cancel"})
    assert created.status_code == 201, created.text
    sweep = created.json()
    assert sweep["runs"] == {"queued": 1, "waiting": 5}
    page = browser.open(f"#/sweeps/{sweep['id']}")
    page.wait_for_selector("#sweep-cancel")
    wait_for(lambda: system.api.get(f"/sweeps/{sweep['id']}").json()["runs"].get("running"),
             timeout=60)
    page.click("#sweep-cancel")
    page.wait_for_function("() => document.getElementById('sweep-status').textContent"
                           " === 'cancelled'", timeout=30_000)
    runs = system.api.get("/runs", params={"group": sweep["points"][0]["group"]}).json()
    after = system.api.get(f"/sweeps/{sweep['id']}").json()
    assert after["runs"] == {"cancelled": 6}
    assert {r["status"] for r in runs["items"]} == {"cancelled"}
    browser.assert_no_console_errors()


def test_sweep_chart_builders_are_pure_data_to_figure_functions(browser):
    browser.open("#/workers")
    result = browser.page.evaluate((HERE / "sweep_charts.js").read_text())
    # A field spanning more than a decade of positive numbers gets a log axis; words a
    # category axis in the sweep's order.
    assert result["axes"] == [{"kind": "log", "values": [0.001, 0.1]},
                              {"kind": "linear", "values": [4, 8]},
                              {"kind": "category", "values": ["b", "a"]}]
    assert result["sigmaAxis"] == "log" and result["dots"] == [1, 3, 5]
    # Each point's mean with its interval (none for one run); a point with no score is not drawn.
    assert result["means"] == [2, 5] and result["up"] == [2, 0] and result["down"] == [1, 0]
    assert result["formX"] == [0, 0] and result["formTicks"] == ["linear", "relu"]
    assert result["dims"] == [["sigma (log)", [-3, -1]], ["form", [0, 0]],
                              ["mean score", [2, 5]]]
    assert result["left"] == 1
    browser.assert_no_console_errors()
