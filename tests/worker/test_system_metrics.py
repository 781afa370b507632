"""worker/system_metrics.py: a worker's CPU, memory and frames over time, in a capped list."""

from __future__ import annotations

import json
import time

from redis import Redis

from backend.telemetry import METRICS_KEEP, metrics_key
from harness.processes import redis_server
from worker import system_metrics


def test_samples_say_cpu_memory_and_frames_played_and_the_list_stays_capped(tmp_path):
    with redis_server(tmp_path) as redis_url:
        connection = Redis.from_url(redis_url)
        sampler = system_metrics.Sampler(connection, "w-1")
        assert sampler.maybe_sample() is None  # not 10 s yet
        system_metrics.count_frames(6000)
        busy = time.process_time() + 0.2
        while time.process_time() < busy:  # a fifth of a second of one core
            pass
        sampler.wall -= system_metrics.SAMPLE_EVERY_S  # as if 10 s had gone by
        sample = sampler.maybe_sample()
        stored = [json.loads(m) for m in connection.lrange(metrics_key("w-1"), 0, -1)]
        for _ in range(METRICS_KEEP + 20):
            sampler.wall -= system_metrics.SAMPLE_EVERY_S
            sampler.maybe_sample()
        kept = connection.llen(metrics_key("w-1"))
    assert stored == [sample]
    assert 500 < sample["frames_per_s"] <= 600  # 6,000 frames in a little over 10 s
    assert 1.0 < sample["cpu_percent"] < 100 and sample["rss_mb"] > 50
    assert kept == METRICS_KEEP
