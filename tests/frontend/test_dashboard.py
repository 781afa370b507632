"""The dashboard in a real Chromium against the real system (`hne up`: API, Redis, a worker).

Each test saves a screenshot of its page under docs/screenshots/ (the README shows them) and
ends by checking that the page logged no console error."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from backend.queue_status import QUEUE_FIELDS
from harness.processes import wait_for
from harness.system import SCREENSHOTS
from worker.evolution.elite_file import load_elite

HERE = Path(__file__).parent
QUICK = {"population_size": 16, "truncation": 4, "elite_candidates": 3,
         "validation_episodes": 5, "max_generations": 3}
# For runs a test needs finished and asks no level of (it reads their scores, if at all, as
# numbers the page must show as stored): CartPole's episodes capped at 100 steps (a learnt
# policy's 500-step episodes cost five times that and show the page nothing more).
CAPPED = {"env": {"id": "CartPole-v1", "max_episode_frames": 100}}
# The compare page once every run's test at the budget has landed and the verdict is drawn.
READY = "#compare-scores[data-ready=true]"


@pytest.fixture(scope="module")
def finished_runs(system):
    """Three short runs in two groups (two DNE seeds, one HNE), run to completion."""
    dne = system.create_run(preset="cartpole-quick", group="dne", repeats=2,
                            config={**QUICK, **CAPPED})
    hne = system.create_run(preset="cartpole-hne", group="hne", config={**QUICK, **CAPPED})
    ids = [*dne["siblings"], hne["id"]]
    for run_id in ids:
        assert system.wait_finished(run_id)["status"] == "completed"
    return ids


def _field_error(page, field: str):
    """The error box beside a form field (the API's 4xx names the field)."""
    return page.locator(f".field[data-field='{field}'] .field-error")


def _points(page) -> int:
    return page.evaluate("() => (document.getElementById('curve').data || [])[5]?.x.length ?? 0")


def test_a_run_submitted_through_the_form_gains_points_live(browser, system):
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    page.fill("[data-field='config.max_generations'] input", "12")
    # Episodes capped at 100 steps through the form's nested env field: the page must grow
    # by a few generations, which a learnt policy's 500-step episodes only make five times
    # longer to come.
    page.fill("[data-field='config.env.max_episode_frames'] input", "100")
    page.fill("#run-name", "from the form")
    page.fill("#run-tags", "quick, form")
    page.fill("#run-notes", "submitted by the browser test")
    browser.screenshot("new-run")
    run_id = browser.submit_run()
    page.wait_for_function("() => document.getElementById('curve')?.data?.[5]?.x.length >= 1",
                           timeout=120_000)
    first = _points(page)
    page.wait_for_function(f"() => document.getElementById('curve').data[5].x.length > {first}",
                           timeout=120_000)
    # The elites table and the weight statistics grow too, without a reload (the page opened
    # before generation 0 was stored; only the stream can have brought them).
    page.wait_for_function("() => document.querySelectorAll('#elites tr[data-generation]')"
                           ".length >= 2 && document.querySelectorAll("
                           "'#histogram-generation option').length >= 2", timeout=120_000)
    assert page.evaluate("() => document.getElementById('weights-over-time').data[2].x.length"
                         ) >= 2
    # The run's log grows with it: the worker's lines, one per chunk and phase.
    page.wait_for_function("() => [...document.querySelectorAll('#run-log-lines li')]"
                           ".some(li => li.textContent.includes('stored: elite validation'))",
                           timeout=30_000)
    # The histogram's generation follows the live run (it stayed at generation 0).
    assert page.evaluate("() => { const s = document.getElementById('histogram-generation');"
                         " return s.value === s.options[s.options.length - 1].value; }")
    stored = system.api.get(f"/runs/{run_id}").json()
    assert stored["name"] == "from the form"
    assert stored["config"]["env"]["max_episode_frames"] == 100
    assert page.locator("#run-page-tags .chip").all_inner_texts() == ["quick", "form"]
    assert page.inner_text("#run-page-notes") == "submitted by the browser test"
    system.api.post(f"/runs/{run_id}/cancel")  # the rest of the run is not needed
    browser.assert_no_console_errors()


def test_runs_are_searched_paged_edited_and_deleted_with_a_confirmation(browser, system):
    ids = []
    for name in ("Searched one", "searched two", "another"):
        ids.append(system.create_run(preset="cartpole-quick", name=name, config=QUICK)["id"])
        system.api.post(f"/runs/{ids[-1]}/cancel")  # listed, edited, deleted: never played
    page = browser.open("#/runs?limit=1")
    page.fill("#run-search", "SEARCHED")
    page.press("#run-search", "Enter")
    page.wait_for_function("() => document.getElementById('runs-summary')?.textContent"
                           ".includes('of 2 runs')")
    assert page.inner_text("#runs-summary") == "1–1 of 2 runs"
    assert page.locator("table.runs tbody tr").all_inner_texts()[0].count("searched two") == 1
    page.click("#runs-next")
    page.wait_for_function("() => document.getElementById('runs-summary')?.textContent"
                           " === '2–2 of 2 runs'")
    assert "Searched one" in page.inner_text("table.runs tbody")
    assert page.locator("#runs-next").count() == 0 and page.locator("#runs-prev").count() == 1

    page = browser.open(f"#/runs/{ids[0]}")
    page.click("#edit")
    page.fill("#run-edit-form [name=name]", "renamed in the page")
    page.fill("#run-edit-form [name=tags]", "kept, edited")
    page.fill("#run-edit-form [name=notes]", "notes written on the run page")
    page.click("#run-edit-save")
    page.wait_for_function("() => document.getElementById('run-name').textContent"
                           ".startsWith('renamed in the page')")
    assert page.locator("#run-page-tags .chip").all_inner_texts() == ["kept", "edited"]
    assert page.inner_text("#run-page-notes") == "notes written on the run page"
    stored = system.api.get(f"/runs/{ids[0]}").json()
    assert (stored["name"], stored["tags"]) == ("renamed in the page", ["kept", "edited"])

    # A refused edit says why beside its field, not in a banner (issue 31).
    page.click("#edit")
    page.fill("#run-edit-form [name=group]", "g" * 201)
    page.click("#run-edit-save")
    refused = page.locator("#run-edit-form .field[data-field='group'] .field-error")
    refused.wait_for()
    assert "at most 200 characters" in refused.inner_text()
    browser.errors[:] = [e for e in browser.errors if "422" not in e]  # the expected answer
    page.click("#run-edit-form button[type=button]")  # Cancel

    page.once("dialog", lambda dialog: dialog.dismiss())  # "Cancel": nothing is deleted
    page.click("#delete")
    assert system.api.get(f"/runs/{ids[0]}").status_code == 200
    asked = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.accept()))
    page.click("#delete")
    page.wait_for_url("**/#/runs")
    assert f"Delete run #{ids[0]}" in asked[0] and "cannot be undone" in asked[0]
    assert system.api.get(f"/runs/{ids[0]}").status_code == 404
    browser.assert_no_console_errors()


def test_live_updates_keep_the_runs_pages_order_size_and_total(browser, system):
    """A live update neither prepends a row to a sorted page nor grows it past its limit
    (issue 31): a run renamed to sort first moves to the top, one renamed to sort last
    leaves the page, and a new run changes the total."""
    group = "live-order"
    ids = system.create_run(preset="cartpole-quick", group=group, repeats=4,
                            config=QUICK)["siblings"]
    for i, run_id in enumerate(ids):
        system.api.post(f"/runs/{run_id}/cancel")
        system.api.patch(f"/runs/{run_id}", json={"name": f"order {'bcde'[i]}"})
    # The list stream is held until after a rename: a change between the page's first read
    # and the stream's start must still reach the page (CI once lost one there).
    held = []
    browser.page.route("**/runs-events*",
                       lambda route: route.continue_() if held else held.append(route))
    page = browser.open(f"#/runs?group={group}&sort=name&order=asc&limit=2")
    names = "() => [...document.querySelectorAll('table.runs tbody tr')].map(r => " \
            "r.children[2].textContent).join(',')"
    page.wait_for_function(f"({names})() === 'order b,order c'")
    wait_for(lambda: page.wait_for_timeout(50) or held, timeout=30,  # the wait lets Playwright
             what="the page to open its list stream")               # call the route handler
    system.api.patch(f"/runs/{ids[3]}", json={"name": "order a"})  # from page 2 to the top
    held[0].continue_()
    page.wait_for_function(f"({names})() === 'order a,order b'", timeout=30_000)
    system.api.patch(f"/runs/{ids[0]}", json={"name": "order z"})  # off this page
    page.wait_for_function(f"({names})() === 'order a,order c'", timeout=30_000)
    extra = system.create_run(preset="cartpole-quick", group=group, name="order y",
                              config=QUICK)["id"]
    system.api.post(f"/runs/{extra}/cancel")
    page.wait_for_function("() => document.getElementById('runs-summary').textContent"
                           " === '1–2 of 5 runs'", timeout=30_000)
    assert page.evaluate(names) == "order a,order c"
    page = browser.open(f"#/runs?group={group}&env=nothing-like-it")
    page.wait_for_selector("#runs-empty")
    assert "No runs match these filters" in page.inner_text("#runs-empty")
    browser.assert_no_console_errors()


def test_selected_runs_are_tagged_archived_and_deleted_together(browser, system):
    """Bulk actions, archive instead of delete, a column chooser and saved views (issue 31)."""
    group = "bulk-actions"
    ids = system.create_run(preset="cartpole-quick", group=group, repeats=3,
                            config=QUICK)["siblings"]
    for run_id in ids:
        system.api.post(f"/runs/{run_id}/cancel")
    page = browser.open(f"#/runs?group={group}")
    page.wait_for_function("() => document.getElementById('runs-summary')?.textContent"
                           " === '1–3 of 3 runs'")
    for run_id in ids[:2]:
        page.check(f"[aria-label='select run {run_id}']")
    assert page.inner_text("#bulk-count") == "2 selected"
    browser.screenshot("bulk-actions")
    page.once("dialog", lambda dialog: dialog.accept("picked"))
    page.click("#bulk-tag")
    page.wait_for_function("() => document.getElementById('bulk-message').textContent"
                           " === 'tagged “picked”: 2 runs.'")
    assert [system.api.get(f"/runs/{i}").json()["tags"] for i in ids] == [
        ["picked"], ["picked"], []]
    for run_id in ids[:2]:
        page.check(f"[aria-label='select run {run_id}']")
    page.click("#bulk-archive")
    page.wait_for_function("() => document.getElementById('runs-summary').textContent"
                           " === '1–1 of 1 runs'", timeout=30_000)
    assert system.api.get(f"/runs/{ids[0]}").json()["archived"] is True

    page = browser.open(f"#/runs?group={group}&archived=true")
    page.wait_for_function("() => document.getElementById('runs-summary')?.textContent"
                           " === '1–2 of 2 runs'")
    assert page.locator("table.runs .badge.archived").count() == 2
    page.check("#select-page")
    asked = []
    page.once("dialog", lambda dialog: (asked.append(dialog.message), dialog.accept()))
    page.click("#bulk-delete")
    page.wait_for_function("() => document.getElementById('bulk-message').textContent"
                           " === 'deleted: 2 runs.'")
    assert "Delete 2 run(s)" in asked[0] and "Archive keeps them" in asked[0]
    assert [system.api.get(f"/runs/{i}").status_code for i in ids] == [404, 404, 200]

    page.click("#column-chooser summary")
    page.uncheck("#column-chooser [data-column='curve']")
    hidden = page.evaluate("() => getComputedStyle(document.querySelectorAll("
                           "'table.runs thead th')[12]).display")
    assert hidden == "none"
    page.once("dialog", lambda dialog: dialog.accept("archived bulk"))
    page.click("#save-view")
    view = page.locator("#saved-views a", has_text="archived bulk")
    assert view.get_attribute("href") == f"#/runs?group={group}&archived=true"
    page.check("#column-chooser [data-column='curve']")  # this browser's choice, put back
    browser.assert_no_console_errors()


def test_the_run_page_says_how_far_the_generation_playing_now_is(browser, system):
    # One long Atari chunk (8 Frostbite episodes of 800 frames, 2 at a time: four rounds of
    # 200 Nature-CNN steps): the first episodes end many seconds before the chunk is stored.
    run = system.create_run(config={"env": {"id": "ALE/Frostbite-v5", "max_episode_frames": 800},
                                    "population_size": 8, "truncation": 2, "chunk_size": 8,
                                    "eval_slots": 2, "max_generations": 1})
    page = browser.open(f"#/runs/{run['id']}")
    page.wait_for_function("() => /Generation 0 · evaluate: \\d+ \\/ 8 episodes · 0 of 1 "
                           "chunks stored · [1-9][\\d,]* frames\\/s on 1 chunk/.test("
                           "document.getElementById('run-progress')?.textContent)",
                           timeout=90_000)
    # Once an episode has ended: how long the phase and the run have left, and the frames
    # being played (frames_total counts only stored generations: it would show 0).
    page.wait_for_function("() => / · about [\\d.]+ (s|min|h|d) left in this generation's "
                           "evaluation$/.test(document.getElementById('run-progress')"
                           ".textContent) && /^Budget 0% spent · about [\\d.]+ (s|min|h|d) of "
                           "training to go$/.test(document.getElementById('run-budget')"
                           ".textContent) && / \\+ [\\d.]+[kMB]? playing$/.test("
                           "document.getElementById('card-frames').textContent)",
                           timeout=90_000)
    browser.screenshot("run-progress")
    system.api.post(f"/runs/{run['id']}/cancel")
    page.wait_for_function("() => document.getElementById('run-progress').textContent === ''",
                           timeout=30_000)
    browser.assert_no_console_errors()


RECORD_NOTIFICATIONS = """(() => {
  window.__notifications = [];
  const Real = window.Notification;
  if (!Real) return;
  window.Notification = class extends Real {
    constructor(title, options) {
      super(title, options);
      window.__notifications.push([title, options.body]);
    }
  };
})()"""


def test_the_run_page_notifies_when_the_run_ends(browser, system):
    """A browser notification when a watched run ends (issue 31; scripts: the webhook)."""
    page = browser.page
    page.context.grant_permissions(["notifications"])
    page.add_init_script(RECORD_NOTIFICATIONS)
    run = system.create_run(preset="cartpole-quick", config={**QUICK, "max_generations": 400})
    browser.open(f"#/runs/{run['id']}")
    page.click("#notify")
    page.wait_for_selector("#notify[disabled]")
    system.api.post(f"/runs/{run['id']}/cancel")
    page.wait_for_function("() => window.__notifications.length === 1", timeout=30_000)
    title, body = page.evaluate("() => window.__notifications[0]")
    assert title == f"Run #{run['id']} cancelled" and body.startswith(run["name"])
    browser.assert_no_console_errors()


def test_a_bad_value_in_the_form_shows_the_fields_error(browser):
    page = browser.open("#/new")
    page.wait_for_selector("[data-field='config.sigma'] input")
    page.fill("[data-field='config.sigma'] input", "-1")
    page.fill("[data-field='config.policy.hidden_sizes'] input", "64, 0")
    page.click("#submit-run")
    sigma = _field_error(page, "config.sigma")
    sigma.wait_for()
    assert "greater than 0" in sigma.inner_text()
    hidden = _field_error(page, "config.policy.hidden_sizes")
    assert "greater than or equal to 1" in hidden.inner_text()
    assert page.url.endswith("#/new")
    browser.screenshot("new-run-error")
    # A 422 is the expected answer; Chromium logs every failed fetch as a console error.
    assert [e for e in browser.errors if "422" not in e] == []


def test_a_cleared_field_is_refused_at_the_field_not_filled_from_the_preset(browser, system):
    """Clearing "Population size" used to start a run with the preset's 64 (issue 31)."""
    before = system.api.get("/runs", params={"limit": 1}).json()["total"]
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    page.fill("[data-field='config.population_size'] input", "")
    page.click("#submit-run")
    error = _field_error(page, "config.population_size")
    error.wait_for()
    assert "a value is required here" in error.inner_text()
    assert page.url.endswith("#/new")
    assert system.api.get("/runs", params={"limit": 1}).json()["total"] == before
    assert [e for e in browser.errors if "422" not in e] == []


def test_the_form_warns_before_submitting_a_hypernetwork_that_compresses_nothing(browser):
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    page.wait_for_selector("#run-check:has-text('1× smaller')")  # DNE: the genome is the policy
    hyper = page.locator("fieldset[data-field='config.hyper']")
    assert hyper.is_hidden()  # the hypernetwork's fields matter to HNE runs only
    page.select_option("[data-field='config.encoding'] select", "hyper")
    assert hyper.is_visible()
    page.wait_for_function("() => /policy of 4,610 \\([4-9][.0-9]*× smaller\\)/"
                           ".test(document.getElementById('run-check').innerText)")
    assert page.locator("#run-check .warning").count() == 0
    # The rank bound beside the compression: cartpole's auto H is z 4 → 8 → 32, linear.
    assert "4-dimensional affine subspace" in page.inner_text("#chunk-space")
    page.select_option("[data-field='config.hyper.sizing'] select", "explicit")
    warning = page.locator("#run-check .warning")
    warning.wait_for()
    assert "hypernetwork compresses nothing" in warning.inner_text()
    assert "54,466" in page.inner_text("#run-check")
    browser.screenshot("new-run-warning")
    browser.assert_no_console_errors()


def test_the_form_shows_the_cost_and_warns_when_validation_would_eat_a_generation(browser):
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    page.wait_for_selector("#run-cost table.cost")
    assert "validation (C 3 × E" in page.inner_text("#run-cost")
    assert page.locator("#run-check .warning").count() == 0
    page.fill("[data-field='config.elite_candidates'] input", "10")
    page.fill("[data-field='config.validation_episodes'] input", "30")
    page.wait_for_selector("#run-check .warning:has-text('validation would take')")
    assert "validation (C 10 × E 30)" in page.inner_text("#run-cost")
    browser.screenshot("new-run-cost")
    browser.assert_no_console_errors()


def test_the_run_page_shows_how_generation_0s_policies_use_their_inputs(browser, finished_runs):
    hne = finished_runs[2]
    page = browser.open(f"#/runs/{hne}")
    page.wait_for_selector("#initial-policies table.probe")
    layers = page.locator("#initial-policies > table.probe tbody tr").evaluate_all(
        "rows => rows.map(r => r.dataset.layer)")
    assert layers == ["fc1", "fc2", "out"]
    text = page.inner_text("#initial-policies")
    assert "pick the same action on every observation" in text
    assert "smaller" in page.inner_text("#elite-sizes")
    steps = page.locator("#mutation-steps tbody tr").evaluate_all(
        "rows => rows.map(r => r.dataset.layer || r.cells[0].innerText)")
    assert steps == ["fc1", "fc2", "out", "median"]
    assert "H-mutation" in page.inner_text("#mutation-steps thead")
    assert "z-mutation" in page.inner_text("#mutation-steps thead")
    assert "affine subspace" in page.inner_text("#chunk-space")
    page.locator("#initial-policies").screenshot(path=str(SCREENSHOTS / "initial-policies.png"))
    browser.assert_no_console_errors()


def test_the_form_refuses_6e_and_shows_cross_field_errors_beside_their_fields(browser):
    page = browser.open("#/new")
    page.select_option("#preset", "cartpole-quick")
    sigma = page.locator("[data-field='config.sigma'] input")
    sigma.fill("")
    sigma.press_sequentially("6e")  # a browser shows it, but reports no number
    page.fill("[data-field='config.population_size'] input", "4")
    page.fill("[data-field='config.truncation'] input", "5")
    page.click("#submit-run")
    error = _field_error(page, "config.sigma")
    error.wait_for()
    assert "valid number" in error.inner_text()
    assert page.url.endswith("#/new")
    sigma.fill("0.05")
    page.click("#submit-run")
    truncation = _field_error(page, "config.truncation")
    truncation.wait_for()
    assert truncation.inner_text() == "must not exceed population_size"
    assert page.url.endswith("#/new")
    assert [e for e in browser.errors if "422" not in e] == []


def test_choosing_no_preset_resets_the_form_to_the_defaults(browser):
    page = browser.open("#/new")
    page.select_option("#preset", "frostbite-paper-dne")
    env = page.locator("[data-field='config.env.id'] input")
    page.wait_for_function("() => document.querySelector(\"[data-field='config.env.id'] input\")"
                           ".value === 'ALE/Frostbite-v5'")
    page.select_option("#preset", "")
    assert env.input_value() == "CartPole-v1"
    assert page.locator("[data-field='config.population_size'] input").input_value() == "64"
    assert page.locator("[data-field='config.max_generations'] input").input_value() == "100"
    browser.assert_no_console_errors()


def test_the_runs_table_lists_runs_with_status_and_curves(browser, finished_runs):
    page = browser.open("#/runs")
    for run_id in finished_runs:
        page.wait_for_selector(f"tr[data-run-id='{run_id}'] .badge:text('completed')")
    # Attached, not visible: a capped run's curve may be flat, a path of no height, which
    # Playwright counts as hidden; its points are the run's generations, one each.
    spark = page.wait_for_selector(f"tr[data-run-id='{finished_runs[0]}'] .spark path",
                                   state="attached")
    assert spark.get_attribute("d").count("L") == QUICK["max_generations"] - 1
    browser.screenshot("runs")
    page = browser.open("#/runs?group=hne")
    page.wait_for_selector(f"tr[data-run-id='{finished_runs[2]}']")
    assert page.locator("tbody tr").count() == 1
    browser.assert_no_console_errors()


def test_an_elite_downloads_as_valid_genome_json(browser, finished_runs):
    run_id = finished_runs[0]
    page = browser.open(f"#/runs/{run_id}")
    link = page.locator("a.download-json").first
    link.wait_for()
    with page.expect_download() as info:
        link.click()
    text = Path(info.value.path()).read_text()
    document = load_elite(text)
    assert document.config.seed == 0 and document.genome["init_seed"] >= 0
    assert json.loads(text)["format"] == document.format == "hne-elite"
    browser.assert_no_console_errors()


def test_the_elites_table_shows_the_newest_25_and_on_request_every_generations(
        browser, system):
    run_id = system.create_run(preset="cartpole-quick", config={
        **QUICK, **CAPPED, "population_size": 8, "truncation": 2, "elite_candidates": 2,
        "validation_episodes": 2, "max_generations": 28})["id"]
    assert system.wait_finished(run_id)["status"] == "completed"
    stored = [e["generation"] for e in system.api.get(f"/runs/{run_id}/elites").json()]
    assert len(stored) == 28
    page = browser.open(f"#/runs/{run_id}")
    rows = "table.elites tbody tr"
    page.wait_for_selector(f"{rows}[data-generation='{stored[-1]}']")

    def shown() -> list[int]:
        return [int(g) for g in page.locator(rows).evaluate_all(
            "rs => rs.map(r => r.dataset.generation)")]

    assert shown() == stored[::-1][:25]  # the newest first
    more = page.locator("#elites-more")
    assert more.inner_text() == "Show all 28 elites (the newest 25 are shown)"
    more.click()
    assert shown() == stored[::-1]
    more.click()
    assert shown() == stored[::-1][:25]
    browser.assert_no_console_errors()


def test_the_weight_statistics_view_overlays_the_direct_init(browser, finished_runs):
    page = browser.open(f"#/runs/{finished_runs[2]}")  # the HNE run
    page.wait_for_function("() => document.getElementById('weights-histogram')?.data?.length == 2")
    names = page.evaluate("() => document.getElementById('weights-histogram').data"
                          ".map(t => t.name)")
    assert names[1] == "direct init (DNE)"
    assert page.evaluate("() => document.getElementById('scales').data.length") >= 1
    page.select_option("#layer", index=1)
    page.wait_for_function("() => document.getElementById('weights-over-time').data.length === 6")
    browser.screenshot("run")
    browser.assert_no_console_errors()


def test_a_replay_shows_its_returns_and_video(browser, finished_runs):
    page = browser.open(f"#/runs/{finished_runs[1]}")
    page.fill("#replay-episodes", "3")
    page.locator("#replay-button").wait_for()
    page.wait_for_selector("#replay-button:not([disabled])")
    page.click("#replay-button")
    page.wait_for_selector("img.replay-video", timeout=120_000)
    assert "identical to the recorded" in page.inner_text("#replay")
    assert "Elite of generation 2: mean return" in page.inner_text("#replay")  # the latest
    page.wait_for_function("() => document.querySelector('img.replay-video').naturalWidth > 0")
    page.locator("#elites").screenshot(path=str(SCREENSHOTS / "replay.png"))
    browser.assert_no_console_errors()


def test_the_run_page_tests_any_generation_s_elite_on_fresh_seeds(browser, system,
                                                                 finished_runs):
    page = browser.open(f"#/runs/{finished_runs[1]}")
    page.fill("#test-episodes", "4")
    page.locator("tr[data-generation='1'] .test-elite").click()
    page.wait_for_selector("#elite-test .test-result", timeout=120_000)
    [test] = [t for t in system.api.get(f"/runs/{finished_runs[1]}/tests").json()
              if (t["generation"], t["episodes"]) == (1, 4)]
    assert test["status"] == "completed"
    text = page.inner_text("#elite-test")
    assert "Test of generation 1's elite: mean return" in text and "4 fresh episodes" in text
    browser.assert_no_console_errors()


def test_compare_draws_bands_for_three_runs_in_two_groups(browser, finished_runs):
    page = browser.open("#/compare?groups=dne,hne")
    page.wait_for_function("() => document.getElementById('compare-chart')?.data?.length === 6")
    fills = page.evaluate("() => document.getElementById('compare-chart').data.map(t => t.fill)")
    assert fills.count("tonexty") == 2  # one CI band per group
    assert page.locator("#compare-tables .member a").count() == 3
    assert page.locator("table.per-seed tbody tr").count() == 3  # every seed's own score
    assert page.locator("#share-link").get_attribute("href").endswith("#/compare?groups=dne,hne")
    page.wait_for_selector(READY)  # scored by tests, validation and its bias beside them
    assert "validation − test" in page.inner_text("table.per-seed thead")
    browser.screenshot("compare")
    browser.assert_no_console_errors()


# Records, from before the page is opened, what the compare page showed of its pending tests.
WATCH_PENDING = """() => {
  window.pendingSeen = [];
  new MutationObserver(() => {
    const note = document.querySelector('.pending-tests');
    const text = note && note.textContent;
    if (text && !window.pendingSeen.includes(text)) window.pendingSeen.push(text);
  }).observe(document.body, { childList: true, subtree: true });
}"""


def test_compare_shows_its_tests_pending_then_the_verdict_on_tests_beside_the_bias(
        browser, system):
    """Issue 49 through the real system: a comparison asks for the tests of its runs' elites at
    the budget, which workers play. The page's first answer is certain to have them pending
    (no test of these new runs existed before it asked), so it says so, and gives no verdict,
    until it reads them landed; then the verdict is on the tests, with validation beside it."""
    ids = {group: [system.create_run(preset="cartpole-quick", group=group, config={
        **QUICK, **CAPPED, "algorithm": algorithm, "seed": seed})["id"] for seed in (41, 42)]
        for group, algorithm in (("tested-ga", "ga"), ("tested-rs", "rs"))}
    for run_id in (i for group in ids.values() for i in group):
        assert system.wait_finished(run_id)["status"] == "completed"
    page = browser.open("#/runs")
    page.wait_for_selector("#run-search")
    page.evaluate(WATCH_PENDING)
    page.evaluate("() => { location.hash = '#/compare?groups=tested-ga,tested-rs'; }")
    page.wait_for_selector(READY)
    assert page.evaluate("() => window.pendingSeen")[0].startswith("4 tests pending")
    page.wait_for_selector("table.pairs tbody tr")
    body = system.api.post("/compare", json={"groups": ["tested-ga", "tested-rs"]}).json()
    finals = body["final_scores"]
    assert finals["ready"] and finals["pending"] == [] and finals["score"] == "test"
    shown = page.locator("table.per-seed td.test-score").all_inner_texts()
    assert [float(text.replace(",", "")) for text in shown] == pytest.approx(
        [r["score"] for group in finals["runs"].values() for r in group], abs=0.006)
    for group in ids:  # each run's score is its stored test, played by a worker
        for row in finals["runs"][group]:
            tests = system.api.get(f"/runs/{row['run']}/tests").json()
            assert [(t["generation"], t["status"]) for t in tests] == [
                (row["generation"], "completed")]
    assert "Selection bias" in page.inner_text("#compare-scores")
    assert "Every run is scored at" in page.inner_text("#budget")
    browser.assert_no_console_errors()


def test_compare_overlays_each_run_diffs_their_configs_and_exports_figure_and_data(
        browser, finished_runs):
    """What MLflow / W&B users reach for (issue 31): every run's own curve under its group's
    band, the config fields in which the runs differ, and the comparison as files."""
    page = browser.open("#/compare?groups=dne,hne&each=1")
    page.wait_for_function("() => document.getElementById('compare-chart')?.dataset.runs === '3'")
    traces = page.evaluate("() => document.getElementById('compare-chart').data.map("
                           "t => [t.name, t.line.shape || '', t.opacity ?? 1])")
    assert sorted(t[0] for t in traces[:3]) == sorted(f"#{i}" for i in finished_runs)
    assert all(t[1:] == ["hv", 0.5] for t in traces[:3]) and len(traces) == 3 + 6
    browser.screenshot("compare-overlay")
    page.wait_for_selector("#config-diff table.config-diff")
    fields = page.locator("#config-diff tbody th").all_inner_texts()
    assert {"encoding", "seed"} <= set(fields) and "population_size" not in fields
    page.locator("#config-diff").screenshot(path=str(SCREENSHOTS / "config-diff.png"))
    files = {}
    for button in ("#export-csv", "#export-json", "#export-png", "#export-svg"):
        with page.expect_download() as info:
            page.click(button)
        files[button] = Path(info.value.path()).read_bytes()
    rows = files["#export-csv"].decode().splitlines()
    assert rows[0].startswith("group,run,seed,generation,score,test,validation,bias")
    assert len(rows) == 1 + 3
    assert set(json.loads(files["#export-json"])["groups"]) == {"dne", "hne"}
    assert files["#export-png"].startswith(b"\x89PNG") and b"<svg" in files["#export-svg"][:200]
    browser.assert_no_console_errors()


def _shown_p(p: float | None) -> str:
    """A p-value as the compare page prints it."""
    return "–" if p is None else f"{p:.4f}" if p >= 1e-4 else f"{p:.2e}".replace("e-0", "e-")


def test_compare_shows_adjusted_p_equivalence_detectable_effect_and_interval_methods(
        browser, system, finished_runs):
    """Two more groups of two (random search, and HNE) beside the two DNE seeds: three pairs, so
    Holm's adjustment differs from the raw p-values; a margin gives an equivalence verdict."""
    ids = [*system.create_run(preset="cartpole-quick", group="rs", repeats=2,
                              config={**QUICK, "algorithm": "rs"})["siblings"],
           *system.create_run(preset="cartpole-hne", group="hne2", repeats=2,
                              config=QUICK)["siblings"]]
    for run_id in ids:
        assert system.wait_finished(run_id)["status"] == "completed"
    page = browser.open("#/compare?groups=dne,hne2,rs&margin=20&unit=percent&ref=dne&plan=50")
    page.wait_for_selector("table.pairs tbody tr")
    body = system.api.post("/compare", json={"groups": ["dne", "hne2", "rs"], "margin": 20,
                                             "margin_unit": "percent", "reference": "dne",
                                             "plan_effect": 50}).json()["final_scores"]
    rows = page.locator("table.pairs tbody tr")
    assert rows.count() == 3
    headers = page.locator("table.pairs thead th").all_inner_texts()
    assert {"p", "p (holm)", "TOST p (holm)", "seeds to detect 50", "verdict"} <= set(headers)
    assert "detectable at 80% power" in headers
    for i, pair in enumerate(body["pairs"]):
        cells = dict(zip(headers, rows.nth(i).locator("td").all_inner_texts(), strict=True))
        assert cells["a"] == pair["a"] and cells["b"] == pair["b"]
        assert cells["p (holm)"] == _shown_p(pair["p_adjusted"])
        assert cells["p"] == _shown_p(pair["p_value"])
        assert cells["verdict"]  # the verdict in words, from the adjusted tests
    assert "95% CI (t-interval)" in page.locator("table.final-scores thead").inner_text()
    assert "Student's t-interval" in page.inner_text("#ci-method")
    assert "Holm-adjusted over the 3 pairs" in page.inner_text("#adjustment")
    assert "20% of |mean| of dne" in page.inner_text("#margin")
    assert "Every run is scored at" in page.inner_text("#budget")
    assert "t-interval" in page.evaluate(
        "() => document.getElementById('compare-chart').layout.title.text")
    page.wait_for_selector("#aggregate-env-0-profile .main-svg")
    assert "IQM" in page.inner_text("#aggregate-env-0")
    browser.screenshot("compare-statistics")
    browser.assert_no_console_errors()


def test_a_clone_says_it_repeats_its_run_and_compare_counts_the_pair_once(
        browser, system, finished_runs):
    runs = [system.create_run(preset="cartpole-quick", group="repeats", config={
        **QUICK, **CAPPED, "seed": seed})["id"] for seed in (21, 22)]
    clone = system.api.post(f"/runs/{runs[0]}/clone").json()["id"]
    for run_id in (*runs, clone):
        assert system.wait_finished(run_id)["status"] == "completed"
    page = browser.open(f"#/runs/{clone}")
    page.wait_for_selector("#repeat-of")
    assert f"repeat of #{runs[0]} (the same config and seed)" in page.inner_text("#repeat-of")
    page.wait_for_function("() => document.getElementById('curve')?.data?.length === 6")
    page.wait_for_selector("#fan .xtick text")
    ticks = page.evaluate("() => [...document.querySelectorAll('#fan .xtick text')]"
                          ".map((t) => t.textContent)")
    assert ticks and all(t.strip().isdigit() for t in ticks), ticks  # no "0.5" generation
    raw = page.evaluate("() => document.getElementById('curve').data[5].y")
    page.locator("#smoothing").fill("0.9")  # the EMA slider redraws both curves
    page.wait_for_function("() => document.getElementById('curve').layout.yaxis.title.text"
                           ".endsWith('smoothed 0.9')")
    smooth = page.evaluate("() => document.getElementById('curve').data[5].y")
    last, expected = 0.0, []
    for n, y in enumerate(raw, start=1):
        last = last * 0.9 + 0.1 * y
        expected.append(last / (1 - 0.9 ** n))
    assert smooth == pytest.approx(expected, abs=1e-9) and smooth[0] == pytest.approx(raw[0])
    assert "smoothed 0.9" in page.evaluate(
        "() => document.getElementById('fan').layout.yaxis.title.text")
    page = browser.open("#/compare?groups=repeats")
    page.wait_for_selector("#repeats")
    assert f"run {clone} repeats run {runs[0]}" in page.inner_text("#repeats")
    members = page.inner_text("#compare-tables")
    assert f"#{runs[0]}" in members and f"#{runs[1]}" in members and f"#{clone}" not in (
        members.split("Repeats left out")[0])
    # One group: its final scores are shown (n = 2, the clone not counted), tested against
    # nothing; a one-run group is shown as well (n = 1, no interval).
    page.wait_for_selector(READY)
    assert page.locator("table.final-scores tbody tr td").nth(1).inner_text() == "2"
    assert page.locator("#no-pairs").count() == 1
    page = browser.open(f"#/compare?groups=repeats&runs={finished_runs[2]}")
    page.wait_for_selector("#no-test")
    assert "(1 run)" in page.inner_text("#no-test")
    browser.assert_no_console_errors()


SPILLS = """() => {
  const inside = (a, b) => a.top >= b.top - 1 && a.bottom <= b.bottom + 1;
  const meets = (a, b) => a.width && b.width && a.left < b.right && b.left < a.right
    && a.top < b.bottom && b.top < a.bottom;
  const found = [];
  for (const chart of document.querySelectorAll('.js-plotly-plot')) {
    const box = chart.getBoundingClientRect();
    const legend = chart.querySelector('.legend');
    if (legend && !inside(legend.getBoundingClientRect(), box)) found.push(`${chart.id}: legend`);
    const title = chart.querySelector('.gtitle');
    const bar = chart.querySelector('.modebar');
    if (title && bar && meets(title.getBoundingClientRect(), bar.getBoundingClientRect()))
      found.push(`${chart.id}: toolbar over the title`);
  }
  return found; }"""


def test_no_legend_leaves_its_card_and_no_toolbar_covers_a_title(browser, finished_runs):
    """Legends spilled over the next card ("Frames per generation" over "Parameters"), and on
    a phone Plotly's toolbar sat on chart titles (issue 31)."""
    page = browser.page
    for size in (None, PHONE):
        if size:
            page.set_viewport_size(size)
        for route, ready in ((f"#/runs/{finished_runs[0]}", "#frames-split .legend"),
                             ("#/compare?groups=dne,hne", "#compare-chart .legend")):
            browser.open(route)
            page.wait_for_selector(ready)
            page.hover(".js-plotly-plot >> nth=0")  # the toolbar shows on hover
            # A legend's refit is one relayout after its draw: wait for the page to settle
            # with nothing out of place, and say what still is if it never does.
            with contextlib.suppress(PlaywrightTimeout):
                page.wait_for_function(f"() => ({SPILLS})().length === 0", timeout=10_000)
            assert page.evaluate(SPILLS) == [], (route, size)
    browser.assert_no_console_errors()


def test_the_api_docs_render_with_every_request_kept_on_this_server(browser, system):
    """/docs and /redoc were blank offline: their scripts came from a CDN (issue 31). Any
    request off this server is refused here, as an offline machine would."""
    page = browser.page
    elsewhere = []

    def local_only(route):
        if route.request.url.startswith(system.base):
            route.continue_()
        else:
            elsewhere.append(route.request.url)
            route.abort()

    page.route("**/*", local_only)
    page.goto(f"{system.base}/docs")
    page.wait_for_selector(".swagger-ui .info .title", timeout=30_000)
    assert "HNE Lab" in page.inner_text(".swagger-ui .info .title")
    page.wait_for_selector(".opblock-tag", timeout=30_000)  # the operations, from openapi.json
    page.goto(f"{system.base}/redoc")
    page.wait_for_selector("h1", timeout=30_000)
    assert "HNE Lab" in page.inner_text("h1")
    # ReDoc's footer asks its CDN for a logo and hides the image when that fails (its
    # onError): the one request off this server, and harmless.
    assert set(elsewhere) <= {REDOC_LOGO}, elsewhere
    refused = "console: Failed to load resource: net::ERR_FAILED"  # that logo, refused above
    browser.errors[:] = [e for e in browser.errors if e != refused or not elsewhere]
    browser.assert_no_console_errors()


REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"


PHONE = {"width": 390, "height": 844}
WIDER_THAN_PHONE = """() => {
  const scrolls = (e) => { for (let a = e.parentElement; a; a = a.parentElement) {
    if (['auto', 'scroll'].includes(getComputedStyle(a).overflowX)) return true; } return false; };
  return [...document.querySelectorAll('body *')]
    .filter((e) => e.getBoundingClientRect().right > window.innerWidth + 1 && !scrolls(e))
    .slice(0, 5).map((e) => `${e.tagName}.${e.className}#${e.id}`); }"""


def test_every_page_fits_a_390_px_phone_without_scrolling_sideways(browser, finished_runs):
    """Wide tables scroll inside their own box; the page itself never does."""
    page = browser.page
    page.set_viewport_size(PHONE)
    for route, ready in ((f"#/runs/{finished_runs[0]}", "#curve .main-svg"),
                         ("#/runs", "table.runs tbody tr"),
                         ("#/new", "select[data-field='config.algorithm']"),  # the schema's form
                         ("#/compare?groups=dne,hne", "#compare-chart .main-svg"),
                         ("#/workers", "table.workers")):
        browser.open(route)
        page.wait_for_selector(ready)
        width = page.evaluate("() => document.documentElement.scrollWidth")
        assert width <= PHONE["width"], (route, width, page.evaluate(WIDER_THAN_PHONE))
        if route.startswith("#/runs/"):
            browser.screenshot("run-phone")
    browser.assert_no_console_errors()


def test_the_workers_page_shows_the_worker_and_the_queue(browser, system):
    page = browser.open("#/workers")
    # A worker row saying it is alive (the page refreshes; a worker registers at its start).
    page.wait_for_function("() => [...document.querySelectorAll('table.workers tbody tr')]"
                           ".some(r => r.children[7]?.textContent === 'yes')", timeout=60_000)
    assert "hne" in page.inner_text("table.workers")  # the queue it reads
    assert page.locator("table.queues tbody tr").count() == 2  # portable runs' and bf16 runs'
    assert "hne-bf16" in page.inner_text("table.queues")
    # Its columns and their meanings are the API's (queue_status.QUEUE_FIELDS).
    headers = page.locator("table.queues thead th")
    assert headers.all_inner_texts() == ["queue", *QUEUE_FIELDS]
    assert headers.nth(3).get_attribute("title") == QUEUE_FIELDS["abandoned"]
    # System metrics over time, a sample each 10 s from the worker's heartbeat thread.
    page.wait_for_function("() => /^\\d+% /.test(document.querySelector("
                           "\"table.workers td[data-metric='cpu_percent']\")?.textContent)",
                           timeout=30_000)
    memory = page.inner_text("table.workers td[data-metric='rss_mb']").strip()
    assert memory.endswith("MB") and float(memory.split()[0].replace(",", "")) > 50
    browser.screenshot("workers")
    browser.assert_no_console_errors()


def test_chart_builders_are_pure_data_to_figure_functions(browser):
    browser.open("#/workers")
    result = browser.page.evaluate((HERE / "chart_builders.js").read_text())
    assert result["traces"] == 6 and result["elite"] == [8, 9, 10]
    assert result["upper"] == [9, 10, 11]
    assert result["extX"] == [[2]] * 6 and result["extTraces"] == [0, 1, 2, 3, 4, 5]
    assert result["wallX"] == [0, 1, 2]
    assert result["spark"] == "M0.0,10.0L5.0,5.0L10.0,0.0" and result["fan"] == 7
    # A long run's time per generation is stacked areas: a thousand SVG bars take ~0.3 s.
    assert result["timingShort"] == ["bar:", "bar:", "scatter:"]
    assert result["timingLong"] == ["scatter:time", "scatter:time", "scatter:"]
    # Frames per generation: evaluation and validation stacked, the stored figures as they are.
    assert result["framesShort"] == ["bar:", "bar:"]
    assert result["framesLong"] == ["scatter:frames", "scatter:frames"]
    assert result["framesY"] == [[60, 120, 180], [40, 40, 40]]
    # log y: a signed log, so negative returns are drawn; hovered with the raw values
    assert result["symlog"] == [-3.0, -1.0, 0.0, 1.0, 3.0]
    assert result["signedElite"] == [-3.000434, -2.741152, -2.004321]  # -1000, -550, -100
    # smoothing: TensorBoard's debiased EMA, nulls kept as gaps; 0 draws the values as stored
    assert result["ema"] == [1.0, 1.666667, 2.428571, None, 3.266667]
    assert result["emaOff"] == [1, 2]
    assert result["smoothElite"] == [8.0, 8.666667, 9.428571]
    assert result["smoothAxis"] == "episode return, smoothed 0.5"
    # generation axes: no more ticks than generations (whole ticks), at most 10
    assert result["nticks"] == [3, 3, 2, 10] and result["framesXTitle"] == "frames"
    assert result["fmt"] == ["0", "-0.05", "0", "0"]  # a correlation of -0.004 is not "-0"
    assert result["signedRaw"] == [-1000, -550, -100]
    assert result["signedAxis"] == ["linear", "episode return (signed log)", True]
    assert result["signedExtCustom"] == [-100] and result["plainExtKeys"] == ["x", "y"]
    # Signed-log ticks stay apart: 1-2-5 steps on a narrow axis, decades on a wider one,
    # and no ±1 beside 0 on the widest (they overlapped near 0, issue 31).
    assert result["ticks"] == ["-1000 -100 -10 -2 -1 0 1 2 5 10", "-1000 -100 -10 -1 0 1 10",
                               "-1000 -100 -10 0 10"]
    assert result["signedFanMedian"] == [-3.0] * 3
    assert result["signedFanAxis"] == "fitness (signed log)"
    # A performance profile: one step line per group, the fraction of runs above each tau.
    assert result["profile"] == [[["a", "hv", [1, 0.5, 0]], ["b", "hv", [1, 1, 0.5]]],
                                 "fraction of runs > τ"]
    assert result["bandsTitle"] == "Elite score, mean and 95% CI (t-interval)"


def test_log_y_draws_both_charts_of_a_run_whose_returns_are_negative(browser, system):
    """Pendulum's returns are all negative: a plain log axis drew an empty reward chart (and
    the spread chart ignored the box)."""
    run = system.create_run(config={"env": {"id": "Pendulum-v1"}, **QUICK})
    assert system.wait_finished(run["id"])["status"] == "completed"
    page = browser.open(f"#/runs/{run['id']}")
    page.wait_for_function("() => document.getElementById('curve')?.data?.[5]?.x.length === 3")
    page.check("#log-y")
    page.wait_for_function("() => document.getElementById('fan').layout.yaxis.title.text"
                           " === 'fitness (signed log)'")
    drawn = page.evaluate("""() => ['curve', 'fan'].map((id) => {
        const el = document.getElementById(id);
        const lines = [...el.querySelectorAll('.scatterlayer path.js-line')];
        return [el.layout.yaxis.title.text, lines.filter((p) => (p.getAttribute('d') || '')
            .length > 2).length, Math.max(...el.data[el.data.length - 1].customdata)];
    })""")
    browser.screenshot("run-log-y-negative")
    (curve_axis, curve_lines, elite_max), (fan_axis, fan_lines, median_max) = drawn
    assert curve_axis == "episode return (signed log)" and fan_axis == "fitness (signed log)"
    assert curve_lines >= 4 and fan_lines >= 1  # the curves are drawn, not blank
    assert elite_max < 0 and median_max < 0  # raw returns, for the hover: all negative
    browser.assert_no_console_errors()


def test_a_run_whose_only_worker_hangs_is_shown_stalled_with_the_reason(browser, system):
    """Last in the module: it freezes the system's worker (SIGSTOP) for a while, and thaws
    it and waits for its run's end before the next test (the system is shared)."""
    import os
    import signal
    from datetime import UTC, datetime, timedelta

    from sqlalchemy import create_engine, update

    from backend.models import Run
    from harness.processes import children

    (worker,) = [pid for pid, cmd in children(system.process.pid).items()
                 if b"\0worker\0" in cmd]
    os.kill(worker, signal.SIGSTOP)
    try:
        run_id = system.create_run(preset="cartpole-quick", config=QUICK)["id"]
        # As if it had been running for two minutes when its worker hung.
        engine = create_engine(f"sqlite:///{system.directory / 'data' / 'hne.db'}")
        with engine.begin() as connection:
            then = datetime.now(UTC) - timedelta(minutes=2)
            connection.execute(update(Run).where(Run.id == run_id).values(
                status="running", started_at=then, updated_at=then))
        engine.dispose()
        page = browser.open(f"#/runs/{run_id}")
        page.wait_for_selector("#run-stall .error", timeout=30_000)
        # The frozen worker's heartbeat expires within seconds; the banner then says so.
        page.wait_for_function("() => document.getElementById('run-stall').textContent"
                               ".includes('no live worker')", timeout=40_000)
        browser.screenshot("run-stalled")
        workers = browser.open("#/workers")
        workers.wait_for_selector("table.active-runs tr.stalled")
    finally:
        os.kill(worker, signal.SIGCONT)
    # Thawed, the worker's reconciler starts the run and it completes.
    assert system.wait_finished(run_id)["status"] == "completed"
    browser.assert_no_console_errors()


def test_published_points_overlay_a_chart_on_a_linear_or_a_log_axis(browser):
    """bench/_atari_refs.draw, as the studies call it on the compare chart: levels become dotted
    lines, points a labelled trace; Frostbite's on a log axis, MuJoCo's (below 0) on the
    chart's own."""
    import sys

    bench = str(HERE.parents[1] / "bench")  # bench/ imports by bare names (tests/bench)
    if bench not in sys.path:
        sys.path.insert(0, bench)
    from _atari_refs import FROSTBITE, draw
    from _mujoco_plan import references

    page = browser.open("#/workers")
    make = ("() => { document.getElementById('compare-chart')?.remove(); const el = "
            "document.createElement('div'); el.id = 'compare-chart'; document.body.append(el); "
            "return Plotly.newPlot(el, [{x: [0, 2e6], y: [-300, 1500]}]).then(() => null); }")
    read = ("() => { const el = document.getElementById('compare-chart'); return {traces: "
            "el.data.map((t) => t.name || null), y: el.data.at(-1).y, axis: "
            "el.layout.yaxis.type, shapes: (el.layout.shapes || []).length}; }")
    page.evaluate(make)
    draw(page, references("HalfCheetah-v5"), log=False, points_name="Salimans et al.'s ES")
    cheetah = page.evaluate(read)
    page.evaluate(make)
    draw(page, FROSTBITE)
    frostbite = page.evaluate(read)
    assert cheetah == {"traces": [None, "Salimans et al.'s ES"], "y": [-1.35, 793.55, 1589.83],
                       "axis": "linear", "shapes": 1}
    assert frostbite["axis"] == "log" and frostbite["shapes"] == 3
    assert frostbite["traces"] == [None, "Atari 100k (400k frames)"]
    browser.assert_no_console_errors()
