"""How fast the dashboard opens a long run: a 10,000-generation run's page in Chromium, against a
10-generation run's page in the same session (the baseline), served by `hne serve`.

The times are the page's own clock (``performance.now()``, from the start of navigation), which
the run page stamps on each chart when its first draw is done: the reward curve, and the timing
chart, the last chart drawn from the generations; median of several fresh loads.
Usage: python bench/bench_dashboard.py [generations]
"""

from __future__ import annotations

import worker  # noqa: F401  (first: pins torch's CPU kernels, worker/numerics.py)

# isort: split

import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from backend.main import create_app
from backend.settings import Settings
from harness.processes import free_port, wait_healthy
from harness.system import chromium

from _markdown import table, write_section
from bench_api import store_synthetic, synthetic_report

LOADS = 7
GOAL_MS = 1000.0
POPULATION = 100
DRAWN = "() => document.getElementById('timing')?.dataset.drawnMs"
STAMPS = ("() => ['curve', 'timing']"
          ".map((id) => Number(document.getElementById(id).dataset.drawnMs))")


def fill(database_url: str, generations: int) -> list[int]:
    app = create_app(Settings(database_url=database_url))
    rng = np.random.default_rng(0)
    with TestClient(app) as client:
        ids = [client.post("/api/v1/runs", json={"preset": "cartpole-quick"}).json()["id"]
               for _ in range(2)]
        with app.state.sessions() as session:
            for run_id, count in zip(ids, (10, generations), strict=True):
                for g in range(count):
                    store_synthetic(session, run_id,
                                    synthetic_report(g, POPULATION, rng, 10_000))
    return ids


def open_ms(browser, run_id: int) -> tuple[float, float]:
    """Median ms until the reward curve, and until the timing chart, were drawn."""
    curve, timing = [], []
    for _ in range(LOADS):
        page = browser.page
        page.goto("about:blank")
        page.goto(f"{browser.base}/#/runs/{run_id}")
        page.wait_for_function(DRAWN, timeout=60_000)
        drawn = page.evaluate(STAMPS)
        curve.append(drawn[0])
        timing.append(drawn[1])
    return statistics.median(curve), statistics.median(timing)


def main() -> None:
    generations = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    with tempfile.TemporaryDirectory() as tmp:
        database_url = f"sqlite:///{Path(tmp) / 'dash.db'}"
        short, long = fill(database_url, generations)
        port = free_port()
        env = {**os.environ, "DATABASE_URL": database_url}
        env.pop("REDIS_URL", None)
        server = subprocess.Popen([sys.executable, "-m", "worker.cli", "serve", "--port",
                                   str(port)], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        try:
            wait_healthy(f"http://127.0.0.1:{port}/api/v1")
            with chromium(f"http://127.0.0.1:{port}") as browser:
                open_ms(browser, short)  # warm the browser's cache of the static files
                base = open_ms(browser, short)
                heavy = open_ms(browser, long)
                points = browser.page.evaluate(
                    "() => document.getElementById('curve').data[0].x.length")
                assert browser.errors == [], browser.errors
        finally:
            server.terminate()
            server.wait(timeout=30)
    rows = [
        ["10-generation run (baseline)", f"{base[0]:.0f}", "1.00×", f"{base[1]:.0f}", "", ""],
        [f"{generations:,}-generation run ({points:,} points drawn)", f"**{heavy[0]:.0f} ms**",
         f"{heavy[0] / base[0]:.2f}×", f"{heavy[1]:.0f}", f"< {GOAL_MS:.0f} ms",
         "yes" if heavy[0] < GOAL_MS else "no"],
    ]
    body = table(["run page", "curve drawn after (ms, median)", "ratio",
                  "all generation charts drawn after (ms)", "goal", "met"], rows)
    body += (f"\n\nFresh loads of `#/runs/<id>` in Debian's Chromium (headless), {LOADS} each, "
             "against `hne serve` on a SQLite file. The times are the page's own clock "
             "(`performance.now()` from the start of navigation) as the run page stamps it on "
             "a chart when its first draw is done: the reward curve (the run, its thinned "
             "generations, `max_points=1000`, and the curve's Plotly draw), then the fitness "
             "spread, sizes and time-per-generation charts; the weight statistics and the "
             "elites follow.")
    write_section("dashboard", "Dashboard: opening a long run", body)


if __name__ == "__main__":
    main()
