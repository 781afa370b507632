"""Runs recorded by an earlier version replay bit for bit: the same fitness, elites, returns and
frames in every report. This pins the Deep GA and random search across refactors of the engine
(the algorithm registry moved random search out of the GA).

Record again only on purpose (a result-changing change is a new field value, not an edit):
``python -m tests.evolution.test_recorded_runs`` adds the runs of ``_configs`` the fixture
(tests/fixtures/recorded_runs.json) lacks, each with the commit and CPU that played it, and
leaves every recorded one as it was; ``--all`` records every run again.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.factories import make_config
from worker.evolution import loop
from worker.evolution.config import RunConfig
from worker.numerics import cpu_vendor

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "recorded_runs.json"
# What a report says that depends on nothing but the config and seed (no timings).
KEPT = ("kind", "generation", "algorithm", "encoding", "fitness", "elite", "elite_index",
        "elite_validation_mean", "elite_validation_returns", "validation_seeds", "candidates",
        "frames_total", "frames_generation", "episodes_generation", "genome_size",
        "policy_params", "done", "test_returns", "test_seeds", "frames_test")


def _configs() -> dict[str, RunConfig]:
    return {
        "ga-direct": make_config(seed=21, test_episodes=4),
        "ga-hyper": make_config(seed=22, encoding="hyper"),
        "rs-direct": make_config(seed=23, algorithm="rs", test_episodes=3),
        "rs-hyper": make_config(seed=24, algorithm="rs", encoding="hyper"),
        # hyper.forward 'factored', the default of new HNE runs since issue 32.
        "ga-hyper-factored": make_config(seed=25, encoding="hyper", test_episodes=3),
    }


def _played(config: RunConfig) -> list[dict]:
    return [{k: v for k, v in report.model_dump(mode="json").items() if k in KEPT}
            for report in loop.run(config)]


def _fixture() -> dict:
    return json.loads(FIXTURE.read_text())


@pytest.mark.parametrize("name", sorted(_configs()))
def test_a_recorded_run_replays_every_report_bit_for_bit(name):
    """Read as every stored config is (``from_stored``: a field added since, such as
    hyper.mutation_scale, takes the value that means what the config meant when written)."""
    recorded = _fixture()["runs"][name]
    config = RunConfig.from_stored(recorded["config"])
    assert _played(config) == recorded["reports"]


def test_the_recorded_configs_still_read_as_they_were_written():
    """Every recorded field reads back with its recorded value; a section or field added
    since (es, hyper.mutation_scale) takes the value from_stored gives it."""
    for name, recorded in _fixture()["runs"].items():
        dumped = RunConfig.from_stored(recorded["config"]).model_dump(mode="json")
        assert _recorded_keys(dumped, recorded["config"]) == recorded["config"], name


def _recorded_keys(dumped: dict, recorded: dict) -> dict:
    """``dumped`` cut to the keys ``recorded`` has, in nested sections too (a field added to
    a section since, such as hyper.mutation_scale, is not part of what was written)."""
    return {k: _recorded_keys(dumped[k], v) if isinstance(v, dict) else dumped[k]
            for k, v in recorded.items()}


def _record(every: bool) -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, check=True).stdout.strip()
    written_by = f"{commit} (python -m tests.evolution.test_recorded_runs)"
    fixture = {"written_by": written_by, "cpu_vendor": cpu_vendor(), "runs": {}}
    if not every and FIXTURE.exists():
        fixture = _fixture()
    for name, config in _configs().items():
        if name not in fixture["runs"]:
            fixture["runs"][name] = {"config": config.model_dump(mode="json"),
                                     "reports": _played(config), "written_by": written_by,
                                     "cpu_vendor": cpu_vendor()}
    FIXTURE.parent.mkdir(parents=True, exist_ok=True)
    FIXTURE.write_text(json.dumps(fixture, indent=1) + "\n")


if __name__ == "__main__":
    _record(every="--all" in sys.argv)
    sys.exit(0)
