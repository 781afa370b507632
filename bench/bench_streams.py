"""Live streams at lab scale: 10,000 stored runs, 100 open streams, generations being stored.

Measured in one run for today's code and a checkout of an earlier commit (the baseline),
each as real processes: `hne serve` (one API process on a SQLite file, a private Redis), a
writer process storing generations the way a gather does (`crud.advance_run`, with the
writer's own code: the new code publishes each change on Redis, as a worker does), and this
process as the clients: 50 run-list streams, 50 per-run streams (one per run being written),
and a reader timing `GET /runs?limit=50`.

Figures: the list read's p50/p95 with no streams, then with the 100 streams open while
generations are stored; store-to-client latency (a generation's commit in the writer to its
event in a per-run stream, both on this machine's clock); the API process's CPU with the 100
streams open and nothing stored.

Usage: python bench/bench_streams.py [baseline commit] [runs] [seconds of writing]
       python bench/bench_streams.py --report   (the table from the last raw figures)
"""

from __future__ import annotations

import asyncio
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
from _trees import ROOT, checkout

from harness.processes import RedisProcess, free_port, stop, wait_healthy

from _markdown import source_commit, table, this_command, write_section

RAW = ROOT / "docs" / "results" / "streams.json"
DEFAULT_BASELINE = "afeb1af"
LIST_STREAMS = PER_RUN_STREAMS = 50
WRITE_EVERY_S = 0.1  # one generation stored this often, round-robin over the streamed runs
IDLE_S = 10.0
OPEN_TIMEOUT_S = 120.0
READ_TIMEOUT_S = 30.0
GOALS = {"p95_ms": 100.0, "ratio": 2.0, "latency_p95_s": 1.0}


# --- roles run as subprocesses with PYTHONPATH at the tree under test -----------------------

def seed(database_url: str, runs: int) -> None:
    """Migrate, then store ``runs`` queued runs (one commit)."""
    from sqlalchemy.orm import Session

    from backend import crud
    from backend.db import make_engine
    from backend.migrate import upgrade

    upgrade(database_url)
    config = crud.resolve_config(None, {"population_size": 16, "truncation": 4,
                                        "elite_candidates": 2, "validation_episodes": 2})
    engine = make_engine(database_url)
    with Session(engine) as session:
        session.add_all([crud.new_run(config, f"bench-{i}", f"g{i % 20}", [], "")
                         for i in range(runs)])
        session.commit()
    engine.dispose()


def write(database_url: str, redis_url: str, run_ids: list[int], seconds: float) -> None:
    """Store generations round-robin over ``run_ids``; print ``[run, index, commit time]``."""
    import numpy as np

    from backend.db import make_engine, session_factory

    from bench_api import store_synthetic, synthetic_report

    engine = make_engine(database_url)
    try:  # the new code: sessions that publish each change, as a worker's do
        from backend.changes import redis_publisher

        sessions = session_factory(engine, redis_publisher(redis_url))
    except ImportError:  # the baseline: streams poll the database
        sessions = session_factory(engine)
    rng = np.random.default_rng(0)
    index = dict.fromkeys(run_ids, 0)
    end = time.monotonic() + seconds
    k = 0
    while time.monotonic() < end:
        run_id = run_ids[k % len(run_ids)]
        with sessions() as session:
            store_synthetic(session, run_id, synthetic_report(index[run_id], 16, rng, 1000))
        print(json.dumps([run_id, index[run_id], time.time()]), flush=True)
        index[run_id] += 1
        k += 1
        time.sleep(max(0.0, WRITE_EVERY_S - 0.005))
    engine.dispose()


# --- the clients and the measurement -------------------------------------------------------

def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def list_timings(base: str, seconds: float) -> tuple[list[float], int]:
    """Each ``GET /runs?limit=50``'s time (ms) for ``seconds``, and how many timed out (each
    counted at the timeout: an overloaded server's answer, as a user waits for it)."""
    times, timeouts = [], 0
    with httpx.Client(timeout=READ_TIMEOUT_S) as client:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            start = time.perf_counter()
            try:
                response = client.get(f"{base}/runs", params={"limit": 50})
                assert response.status_code == 200, response.text
            except httpx.TimeoutException:
                timeouts += 1
            times.append((time.perf_counter() - start) * 1e3)
            time.sleep(0.05)
    return times, timeouts


class Streams:
    """The 100 streams, in one event loop on a thread of their own."""

    def __init__(self, base: str, run_ids: list[int]) -> None:
        self.base, self.run_ids = base, run_ids
        self.arrivals: dict[tuple[int, int], float] = {}
        self.opened = 0
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)

    def start(self, timeout: float = OPEN_TIMEOUT_S) -> float:
        """Seconds until every stream answered (or ``timeout``: the rest stay pending)."""
        self.thread.start()
        begun = time.monotonic()
        future = asyncio.run_coroutine_threadsafe(self._open_all(), self.loop)
        self.tasks = future.result(timeout)
        while (self.opened < LIST_STREAMS + PER_RUN_STREAMS
               and time.monotonic() - begun < timeout):
            time.sleep(0.1)
        return time.monotonic() - begun

    async def _open_all(self) -> list[asyncio.Task]:
        self.client = httpx.AsyncClient(timeout=httpx.Timeout(60, read=None),
                                        limits=httpx.Limits(max_connections=500))
        paths = [("/runs-events", None)] * LIST_STREAMS + [
            (f"/runs/{run_id}/events", run_id) for run_id in self.run_ids]
        return [asyncio.create_task(self._follow(path, run_id)) for path, run_id in paths]

    async def _follow(self, path: str, run_id: int | None) -> None:
        async with self.client.stream("GET", self.base + path) as response:
            assert response.status_code == 200, response.status_code
            self.opened += 1
            kind = None
            async for line in response.aiter_lines():
                if line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: ") and kind == "generation" and run_id:
                    index = json.loads(line[6:])["index"]
                    self.arrivals.setdefault((run_id, index), time.time())

    def close(self) -> None:
        async def cancel() -> None:
            for task in self.tasks:
                task.cancel()
            await asyncio.gather(*self.tasks, return_exceptions=True)
            await self.client.aclose()

        asyncio.run_coroutine_threadsafe(cancel(), self.loop).result(30)
        self.loop.call_soon_threadsafe(self.loop.stop)


def measure(tree: Path, runs: int, seconds: float) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("REDIS_URL", "DATABASE_URL")}
    env["PYTHONPATH"] = os.pathsep.join([str(tree), str(ROOT / "bench")])
    me = [sys.executable, str(Path(__file__).resolve())]
    with tempfile.TemporaryDirectory() as tmp:
        redis = RedisProcess(Path(tmp))
        redis_url = redis.start()
        database = f"sqlite:///{Path(tmp) / 'hne.db'}"
        subprocess.run([*me, "--seed", database, str(runs)], env=env, check=True)
        port = free_port()
        base = f"http://127.0.0.1:{port}/api/v1"
        log = (Path(tmp) / "serve.log").open("wb")
        api = subprocess.Popen(
            [sys.executable, "-m", "worker.cli", "serve", "--port", str(port)], cwd=tmp,
            env={**env, "DATABASE_URL": database, "REDIS_URL": redis_url,
                 "HNE_FRONTEND_DIR": ""}, stdout=log, stderr=subprocess.STDOUT)
        streams = None
        try:
            wait_healthy(base, timeout=120)
            quiet, _ = list_timings(base, 10.0)
            run_ids = list(range(runs - PER_RUN_STREAMS + 1, runs + 1))
            streams = Streams(base, run_ids)
            open_s = streams.start()
            time.sleep(2.0)
            cpu_before, wall_before = cpu_seconds(api.pid), time.monotonic()
            time.sleep(IDLE_S)
            idle_cpu = (cpu_seconds(api.pid) - cpu_before) / (time.monotonic() - wall_before)
            writer = subprocess.Popen([*me, "--write", database, redis_url,
                                       ",".join(map(str, run_ids)), str(seconds)],
                                      env=env, stdout=subprocess.PIPE, text=True)
            busy, timeouts = list_timings(base, seconds)
            stored = [json.loads(line) for line in writer.stdout]
            writer.wait()
            time.sleep(5.0)  # the last events' time to arrive
            latencies = [streams.arrivals[(r, i)] - at for r, i, at in stored
                         if (r, i) in streams.arrivals]
        finally:
            if streams is not None:
                streams.close()
            stop(api)
            log.close()
            redis.stop()
    return {
        "quiet_p50_ms": statistics.median(quiet), "quiet_p95_ms": percentile(quiet, 0.95),
        "busy_p50_ms": statistics.median(busy), "busy_p95_ms": percentile(busy, 0.95),
        "reads_busy": len(busy), "reads_timed_out": timeouts, "open_s": open_s,
        "opened": streams.opened, "idle_cpu": idle_cpu,
        "stored": len(stored), "delivered": len(latencies),
        "latency_p50_s": percentile(latencies, 0.5), "latency_p95_s": percentile(latencies, 0.95),
        "latency_max_s": max(latencies, default=float("nan")),
    }


def report(results: dict) -> None:
    old, new = results["old"], results["new"]

    def row(name: str, key: str, fmt: str, goal: str = "", met: bool | None = None) -> list:
        return [name, fmt.format(old[key]), f"**{fmt.format(new[key])}**", goal,
                "" if met is None else ("yes" if met else "no")]

    ratio = {k: v["busy_p95_ms"] / v["quiet_p95_ms"] for k, v in results.items()
             if k in ("old", "new")}
    rows = [
        row("`GET /runs?limit=50` p50, no streams", "quiet_p50_ms", "{:.0f} ms"),
        row("`GET /runs?limit=50` p95, no streams", "quiet_p95_ms", "{:.0f} ms"),
        row("… p50 with 100 streams, generations being stored", "busy_p50_ms", "{:.0f} ms"),
        row("… p95 with 100 streams, generations being stored", "busy_p95_ms", "{:.0f} ms",
            f"< {GOALS['p95_ms']:.0f} ms", new["busy_p95_ms"] < GOALS["p95_ms"]),
        ["… p95 with streams ÷ p95 without", f"{ratio['old']:.1f}×",
         f"**{ratio['new']:.1f}×**", f"≤ {GOALS['ratio']:.0f}×",
         "yes" if ratio["new"] <= GOALS["ratio"] else "no"],
        [f"… reads timed out (after {READ_TIMEOUT_S:.0f} s) of those made",
         f"{old['reads_timed_out']} of {old['reads_busy']}",
         f"**{new['reads_timed_out']} of {new['reads_busy']}**", "", ""],
        row("store-to-client latency p50", "latency_p50_s", "{:.2f} s"),
        row("store-to-client latency p95", "latency_p95_s", "{:.2f} s",
            f"< {GOALS['latency_p95_s']:.0f} s", new["latency_p95_s"] < GOALS["latency_p95_s"]),
        row("store-to-client latency, max", "latency_max_s", "{:.2f} s"),
        ["generations stored / delivered to their stream", f"{old['stored']} / "
         f"{old['delivered']}", f"**{new['stored']} / {new['delivered']}**", "all", "yes" if
         new["delivered"] == new["stored"] else "no"],
        row("API CPU, 100 idle streams (share of one core)", "idle_cpu", "{:.1%}"),
        [f"streams open (of {LIST_STREAMS + PER_RUN_STREAMS}), and the time they took",
         f"{old['opened']} in {old['open_s']:.1f} s", f"**{new['opened']} in "
         f"{new['open_s']:.1f} s**", "", ""],
    ]
    body = table(["measure", f"before ({results['baseline']})", "after", "goal", "met"],
                 rows) + "\n\n" + (
        f"{results['runs']:,} runs stored; {LIST_STREAMS} run-list and {PER_RUN_STREAMS} "
        f"per-run streams; one generation stored every {WRITE_EVERY_S:.1f} s for "
        f"{results['seconds']:.0f} s by a separate writer process, round-robin over the "
        "streamed runs; `GET /runs?limit=50` timed by a client in a loop. One `hne serve` "
        "process on a SQLite file with a private Redis; the clients and the writer share the "
        "machine's cores with it. Raw figures: `docs/results/streams.json`.")
    write_section("streams", "Live streams at lab scale: 10,000 runs, 100 streams", body,
                  command=results["command"], commit=results["commit"])


def main() -> None:
    if sys.argv[1:2] == ["--seed"]:
        seed(sys.argv[2], int(sys.argv[3]))
        return
    if sys.argv[1:2] == ["--write"]:
        write(sys.argv[2], sys.argv[3], [int(i) for i in sys.argv[4].split(",")],
              float(sys.argv[5]))
        return
    if sys.argv[1:] == ["--report"]:
        report(json.loads(RAW.read_text()))
        return
    baseline = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_BASELINE
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 10_000
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 30.0
    results: dict = {"baseline": baseline, "runs": runs, "seconds": seconds,
                     "command": this_command(), "commit": source_commit()}
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = checkout(baseline, Path(tmp) / "old")
        RAW.parent.mkdir(parents=True, exist_ok=True)
        for key, tree in (("new", ROOT), ("old", old_tree)):
            results[key] = measure(tree, runs, seconds)
            RAW.write_text(json.dumps(results, indent=2))  # each as soon as it is measured
    report(results)


if __name__ == "__main__":
    main()
