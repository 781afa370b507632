"""A long run's curve page (GET /runs/{id}/generations?max_points=1000, what the run page asks
for): the min/max/last buckets (``backend/crud/results.py``) against the even thinning they
replaced (every k-th generation and the last), on SQLite, for runs of 10,000 and 100,000
generations whose elite jumps once, for one generation, somewhere no k-th row falls. The
table gives the time of each page (median of repeats, the baseline measured in the same
process) and whether the spike is on it.

Usage: python bench/bench_long_curves.py
"""

from __future__ import annotations

import random
import statistics
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy import MetaData, Table, create_engine, or_, select
from sqlalchemy.orm import Session

from backend.crud.results import list_generations
from backend.migrate import upgrade
from backend.models import Generation

from _markdown import table, write_section

POINTS = 1000
REPEATS = 5
SIZES = (10_000, 100_000)
FIELDS = ["index", "frames_total", "elite_validation_mean", "elite_validation_std",
          "fitness_max", "fitness_mean", "fitness_median", "summary", "created_at"]


def _store(url: str, generations: int, spike: int) -> None:
    engine = create_engine(url)
    tables = MetaData()
    runs, rows = (Table(n, tables, autoload_with=engine) for n in ("runs", "generations"))
    now = datetime.now(UTC)
    draw = random.Random(0)
    with engine.begin() as connection:
        connection.execute(runs.insert().values(
            id=1, name="long", status="completed", seed=0, tags=[], notes="", created_at=now,
            updated_at=now, generations_done=generations, frames_total=100 * generations,
            pause_requested=False, algorithm="ga", encoding="direct", env_id="CartPole-v1",
            config={}, genome_size=1, policy_params=1, change_seq=1))
        connection.execute(rows.insert(), [dict(
            run_id=1, index=i, frames_total=100 * (i + 1), frames_generation=100,
            frames_evaluation=100, frames_validation=0, fitness_max=1.0, fitness_mean=1.0,
            fitness_median=1.0, fitness_std=0.0, summary={}, fitness=b"",
            elite_validation_mean=draw.gauss(0, 1) + (50.0 if i == spike else 0.0),
            elite_validation_std=0.0, layer_scales=[], evaluation_wall_s=0.0,
            validation_wall_s=0.0, decode_wall_s=0.0, created_at=now)
            for i in range(generations)])
    engine.dispose()


def _even(session: Session, total: int) -> list[int]:
    """The page as the even thinning gave it (the baseline)."""
    step = -(-total // POINTS)
    query = select(*(getattr(Generation, f) for f in FIELDS)).where(
        Generation.run_id == 1, or_(Generation.index % step == 0, Generation.index == total - 1))
    return [r["index"] for r in session.execute(query.order_by(Generation.index)).mappings()]


def _median(fn) -> tuple[float, list[int]]:
    times, result = [], []
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as directory:
        for size in SIZES:
            spike = size // 2 + 321  # not a multiple of the even thinning's step
            url = f"sqlite:///{Path(directory) / f'long-{size}.db'}"
            upgrade(url)
            _store(url, size, spike)
            engine = create_engine(url)
            with Session(engine) as session:
                even_s, even = _median(lambda: _even(session, size))  # noqa: B023
                bucket_s, page = _median(lambda: [g["index"] for g in list_generations(
                    session, 1, fields=FIELDS, max_points=POINTS)[0]])
            engine.dispose()
            rows.append([f"{size:,}", "even (every k-th)", len(even), f"{even_s * 1e3:,.0f}",
                         "yes" if spike in even else "**no**"])
            rows.append(["", "min/max/last buckets", len(page), f"{bucket_s * 1e3:,.0f}",
                         "yes" if spike in page else "**no**", f"{bucket_s / even_s:.2f}×"])
    write_section("long-curves", "A long run's curve without lost spikes",
                  f"SQLite, the store's query alone (no HTTP), max_points = {POINTS}, medians "
                  f"of {REPEATS}.\n\n"
                  + table(["generations", "thinning", "rows", "time (ms)", "spike kept",
                           "time ÷ even"], [r + [""] * (6 - len(r)) for r in rows]))


if __name__ == "__main__":
    main()
