"""An elite's lineage on the run page, in a real Chromium against `hne up`: every mutation of
its seed list in order, each at the generation and individual that drew its seed, the path
through the generations and a generation's family tree with the elite's line."""

from __future__ import annotations

from worker.evolution.selection import mutation_seed

ACROBOT = {"env": {"id": "Acrobot-v1"}, "population_size": 16, "truncation": 4,
           "elite_candidates": 3, "validation_episodes": 3, "max_generations": 6, "seed": 3}


def test_the_lineage_of_a_finished_runs_elite_follows_its_seed_list(browser, system):
    run = system.create_run(preset="cartpole-quick", config=ACROBOT, name="lineage")
    assert system.wait_finished(run["id"])["status"] == "completed"
    elite = system.api.get(f"/runs/{run['id']}/elites/latest").json()
    mutations = elite["genome"]["mutations"]
    assert len(mutations) >= 2
    page = browser.open(f"#/runs/{run['id']}")
    page.click("#lineage summary")
    page.wait_for_selector("#lineage-mutations tbody tr")
    rows = page.locator("#lineage-mutations tbody tr")
    assert rows.count() == len(mutations)
    for k, (seed, sigma, target) in enumerate(mutations):
        cells = rows.nth(k).locator("td").all_inner_texts()
        position, generation, index = (int(c) for c in cells[:3])
        assert (position, cells[3], cells[4]) == (k, f"mutation of {target}", str(seed))
        assert float(cells[5]) == sigma
        assert mutation_seed(ACROBOT["seed"], generation, index) == seed  # drawn there
    generations = [int(rows.nth(k).locator("td").nth(1).inner_text())
                   for k in range(len(mutations))]
    assert generations == sorted(set(generations))  # one mutation a generation, in order
    path = page.evaluate("() => document.getElementById('lineage-path').data[0].x")
    assert path == list(range(ACROBOT["max_generations"]))
    # The family tree opens at the generation of the last mutation, the elite's line drawn.
    page.wait_for_function("() => (document.getElementById('family-tree').data || [])"
                           ".length === 4")
    assert page.input_value("#family-generation") == str(generations[-1])
    line = page.evaluate("() => document.getElementById('family-tree').data[3].x")
    assert line == [generations[-1] - 1, generations[-1]]
    page.locator("#lineage").screenshot(path=str(browser_screenshot_path("lineage")))
    browser.assert_no_console_errors()


def browser_screenshot_path(name: str):
    from harness.system import SCREENSHOTS

    return SCREENSHOTS / f"{name}.png"
