"""The files of a local run: config.json, generations.jsonl, elite.json, state.json and
initial_policies.json (generation 0's probe).

Every file is replaced atomically (write then rename), so an interrupted run never leaves a torn
file, and ``--resume`` continues from the last saved state.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from worker.evolution.config import RunConfig
from worker.evolution.elite_file import EliteDocument, RecordedEpisodes
from worker.evolution.ga import GAState
from worker.evolution.reports import GenerationReport, InitialPolicies, TestReport
from worker.numerics import numerics_profile


class RunDirectory:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.config_path = root / "config.json"
        self.state_path = root / "state.json"
        self.reports_path = root / "generations.jsonl"
        self.elite_path = root / "elite.json"
        self.probe_path = root / "initial_policies.json"

    def start(self, config: RunConfig) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        _write(self.config_path, config.model_dump_json(indent=2))
        _write(self.reports_path, "")
        for stale in (self.state_path, self.elite_path, self.probe_path):
            stale.unlink(missing_ok=True)

    def save_initial_policies(self, probe: InitialPolicies) -> None:
        _write(self.probe_path, probe.model_dump_json(indent=2))

    def save_state(self, state: GAState) -> None:
        _write(self.state_path, state.model_dump_json())

    def drop_reports_from(self, generation: int) -> None:
        """Forget reports of ``generation`` on: a resumed run recomputes them identically."""
        kept = []
        for line in self.reports_path.read_text().splitlines():
            try:
                report = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line torn by the interruption: it is recomputed
            if report["generation"] < generation:
                kept.append(line)
        _write(self.reports_path, "".join(line + "\n" for line in kept))

    def append(self, report: GenerationReport | TestReport, config: RunConfig) -> None:
        with self.reports_path.open("a") as f:
            f.write(report.model_dump_json() + "\n")
            f.flush()
            os.fsync(f.fileno())
        if isinstance(report, GenerationReport):
            document = EliteDocument(config=config, genome=report.elite,
                                     generation=report.generation,
                                     validation=RecordedEpisodes(
                                         seeds=report.validation_seeds,
                                         returns=report.elite_validation_returns),
                                     numerics=numerics_profile(),
                                     genome_size=report.genome_size,
                                     policy_params=report.policy_params)
        else:
            document = EliteDocument.model_validate_json(self.elite_path.read_text())
            document.test = RecordedEpisodes(seeds=report.test_seeds, returns=report.test_returns)
        _write(self.elite_path, document.model_dump_json(indent=2))


def _write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
