"""The dashboard learns the algorithms from the engine's registry (through /contracts and
/schema/config): the form offers ES with its own settings, an ES run shows its update
statistics, and compare groups runs by method (algorithm x encoding). In a real Chromium
against `hne up`, like test_dashboard.py."""

from __future__ import annotations

from pathlib import Path

# The compare page once every run's test at the budget has landed and the verdict is drawn.
READY = "#compare-scores[data-ready=true]"
ES_QUICK = {"population_size": 12, "validation_episodes": 3, "max_generations": 4}


def _visible(page, selector: str) -> bool:
    return page.locator(selector).first.is_visible()


def test_the_form_offers_es_with_its_own_section_and_an_es_run_draws_its_update_statistics(
        browser, system):
    page = browser.open("#/new")
    algorithm = "select[data-field='config.algorithm']"
    page.wait_for_selector(f"{algorithm} option", state="attached")  # built from the schema
    options = page.eval_on_selector_all(f"{algorithm} option", "os => os.map(o => o.value)")
    assert options == ["ga", "rs", "es"]  # the registry's, in its order
    assert not _visible(page, "fieldset[data-field='config.es']")  # the GA is the default
    assert _visible(page, ".field[data-field='config.truncation']")
    page.select_option("#preset", "cartpole-es")
    assert page.input_value(algorithm) == "es"
    assert _visible(page, "fieldset[data-field='config.es']")
    assert not _visible(page, ".field[data-field='config.truncation']")  # ES ignores it
    assert page.input_value("[data-field='config.es.sigma'] input") == "0.1"
    page.select_option(algorithm, "ga")
    assert not _visible(page, "fieldset[data-field='config.es']")
    page.select_option(algorithm, "es")
    page.fill("[data-field='config.population_size'] input", "12")
    page.fill("[data-field='config.max_generations'] input", "4")
    page.fill("#run-name", "es from the form")
    browser.screenshot("new-run-es")
    run_id = browser.submit_run()
    run = system.wait_finished(run_id)
    assert (run["status"], run["algorithm"], run["config"]["es"]["sigma"]) == (
        "completed", "es", 0.1)
    page.reload()  # the finished run as a new visitor sees it (stats, elites, weights)
    page.wait_for_function("() => document.getElementById('algorithm-stats')?.data?.length === 3")
    page.wait_for_selector("#weights-over-time .main-svg")
    names = page.evaluate("() => document.getElementById('algorithm-stats').data.map(t => t.name)")
    assert names == ["grad norm", "update ratio", "mean norm"]
    # Three updates: the last generation's mean is the run's elite and is not updated.
    assert page.evaluate("() => document.getElementById('algorithm-stats').data[0].y"
                         ".filter((y) => y !== null).length") == 3
    browser.screenshot("run-es")
    browser.assert_no_console_errors()


def test_compare_groups_the_chosen_runs_by_algorithm_and_encoding(browser, system):
    # CartPole capped at 100 steps: the page groups the runs and reads no score of theirs.
    capped = {**ES_QUICK, "env": {"id": "CartPole-v1", "max_episode_frames": 100}}
    ids = [system.create_run(preset=preset, config={**capped, "seed": seed})["id"]
           for preset in ("cartpole-quick", "cartpole-es", "cartpole-es-hne")
           for seed in (1, 2)]
    for run_id in ids:
        assert system.wait_finished(run_id)["status"] == "completed"
    page = browser.open(f"#/compare?runs={','.join(map(str, ids))}&by=method")
    page.wait_for_function("() => document.getElementById('compare-chart')?.data?.length === 9")
    page.wait_for_selector(READY)  # the runs' tests at the budget have landed
    groups = page.locator("table.final-scores tbody tr td:first-child").all_inner_texts()
    assert groups == ["ES-DNE", "ES-HNE", "GA-DNE"]
    assert page.input_value("#compare-by") == "method"
    page.select_option("#compare-by", "group")
    page.click("#compare-button")
    # Each run alone: six groups of one run.
    page.wait_for_function("() => !location.hash.includes('by=method') && document"
                           ".querySelectorAll('table.final-scores tbody tr').length === 6")
    browser.screenshot("compare-by-method")
    browser.assert_no_console_errors()


def test_the_summary_aggregates_methods_across_environments_on_normalised_scores(
        browser, system):
    """The Deep GA and random search, two seeds each on CartPole and Acrobot: the summary puts
    both environments on one scale (0 random, 1 solved) and draws the IQM, the probability of
    improvement and a performance profile, without intervals at 4 scores per method. The
    compare page over the same runs draws each environment apart, each chart with its own
    export: no pooled curve or table."""
    tiny = {"population_size": 8, "truncation": 3, "elite_candidates": 2,
            "validation_episodes": 2, "max_generations": 3}
    ids = [system.create_run(preset="cartpole-quick", group=f"summary {env} {algorithm}",
                             repeats=2, config={**tiny, "env": {"id": env},
                                                "algorithm": algorithm})["siblings"]
           for env in ("CartPole-v1", "Acrobot-v1") for algorithm in ("ga", "rs")]
    for run_id in (i for group in ids for i in group):
        assert system.wait_finished(run_id)["status"] == "completed"
    groups = ",".join(f"summary {env} {algorithm}" for env in ("CartPole-v1", "Acrobot-v1")
                      for algorithm in ("ga", "rs"))
    page = browser.open(f"#/summary?groups={groups}")
    page.wait_for_selector("#aggregate-across-profile .main-svg")
    across = page.inner_text("#across-environments")
    assert "Acrobot-v1, CartPole-v1" in across
    assert "(score − random) / (reference − random)" in across
    assert page.locator("#aggregate-across table.iqm tbody tr td:first-child").all_inner_texts() \
        == ["GA-DNE", "RS"]
    assert "none drawn" in across  # 4 scores per method: no bootstrap interval
    profile = page.evaluate("() => document.getElementById('aggregate-across-profile').data"
                            ".map(t => t.name)")
    assert profile == ["GA-DNE", "RS"]
    browser.screenshot("summary")
    # The compare page over the same runs: a table per environment, no pooled curve or table.
    page = browser.open(f"#/compare?groups={groups}&by=method&each=1")
    page.wait_for_selector("#environments-note")
    assert "2 environments (Acrobot-v1, CartPole-v1)" in page.inner_text("#environments-note")
    assert "share no axis" in page.inner_text("#no-curves")
    titles = page.locator("section.environment-scores > h2:first-child").all_inner_texts()
    assert titles == ["Acrobot-v1", "CartPole-v1"]
    page.wait_for_selector(READY)
    answer = system.api.post("/compare", json={"groups": groups.split(","), "by": "method"})
    for i, entry in enumerate(answer.json()["by_environment"].values()):
        assert entry["curves"] is not None, entry["curves_note"]  # 3 generations a run
        # A band and a mean per method and each of the environment's 4 runs, on its own chart.
        page.wait_for_function(f"() => document.getElementById('compare-chart-env-{i}')"
                               "?.data?.length === 6 + 4")
        names = page.evaluate(f"() => document.getElementById('compare-chart-env-{i}').data"
                              ".slice(0, 4).map(t => t.name)")
        runs = entry["final_scores"]["runs"]
        assert sorted(names) == sorted(f"#{r['run']}" for g in runs.values() for r in g)
        rows = page.locator(f"#scores-env-{i} table.final-scores tbody tr td:first-child")
        assert rows.all_inner_texts() == ["GA-DNE", "RS"]
        assert "over the 2 pairs shown" in page.inner_text(f"#adjustment-env-{i}")
        # Each environment's chart is exported on its own (there is no pooled one to export).
        for fmt, magic in (("png", b"\x89PNG"), ("svg", b"<svg")):
            with page.expect_download() as info:
                page.click(f"#export-{fmt}-env-{i}")
            slug = ("acrobot-v1", "cartpole-v1")[i]
            assert info.value.suggested_filename == f"comparison-{slug}.{fmt}"
            assert magic in Path(info.value.path()).read_bytes()[:200]
    assert page.locator("#export-png").is_disabled() and page.locator("#export-svg").is_disabled()
    browser.assert_no_console_errors()


def test_the_aggregates_show_atari_5_s_predicted_median_for_groups_with_all_five_games(browser):
    """The section drawn from the compare endpoint's ``aggregates.atari5`` (backend/atari5.py
    computes it here: five real Atari runs per group are minutes of emulation)."""
    from backend.atari5 import ANCHORS, env_id, predicted_medians
    from worker.evolution.presets import ATARI_5

    atari5 = predicted_medians({env_id(g): {"GA-DNE": [ANCHORS[g][1]] * 2,
                                            "RS": [ANCHORS[g][0]]} for g in ATARI_5})
    browser.open("#/workers")
    section = browser.page.evaluate("""async (atari5) => {
      const { aggregateSections } = await import("/js/pages/compare_stats.js");
      const root = document.createElement("div");
      root.append(...aggregateSections({ per_environment: {}, across_environments: null, atari5 }));
      document.body.append(root);
      return { rows: [...root.querySelectorAll("#atari5 table.atari5 tbody tr")]
                 .map((r) => [...r.children].map((c) => c.textContent)),
               heads: [...root.querySelectorAll("#atari5 th")].map((c) => c.textContent),
               text: root.querySelector("#atari5").innerText };
    }""", atari5)
    assert section["heads"] == ["group", "predicted median (percent of human)",
                                *(f"{g} (% human)" for g in ATARI_5)]
    assert section["rows"] == [["GA-DNE", "85.1", *["100 (n = 2)"] * 5],
                               ["RS", "0", *["0 (n = 1)"] * 5]]
    assert "not a measurement of the 57 games and not an interval" in section["text"]
    browser.assert_no_console_errors()
