"""The backend stays light and apart: it never imports worker/tasks.py, and serving the API
(creating and listing runs) never loads torch or gymnasium."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from tests.factories import make_atari_config, make_config
from worker.evolution.encoding import build_encoding
from worker.evolution.sizes import parameter_counts

BACKEND = Path(__file__).resolve().parents[2] / "backend"


def test_backend_never_imports_the_worker_tasks_module():
    offenders = []
    for path in BACKEND.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            if any(n == "worker.tasks" or n.startswith("worker.tasks.") for n in names):
                offenders.append(str(path))
    assert offenders == []


def test_serving_runs_loads_neither_torch_nor_gymnasium(tmp_path):
    code = f"""
import sys
from fastapi.testclient import TestClient
from backend.main import create_app
from backend.settings import Settings
app = create_app(Settings(database_url="sqlite:///{tmp_path / 'light.db'}"))
with TestClient(app) as client:
    assert client.post("/api/v1/runs", json={{"preset": "frostbite-paper-hne"}}).status_code == 201
    assert client.get("/api/v1/runs").json()["total"] == 1
    client.get("/api/v1/presets"); client.get("/api/v1/environments")
print(sorted(m for m in ("torch", "gymnasium", "ale_py") if m in sys.modules))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("config", [
    make_config(), make_config(encoding="hyper"),
    make_config(encoding="hyper", hyper={"generate_biases": True, "sizing": "explicit",
                                          "chunk_size": 100}),
    make_atari_config(), make_atari_config(encoding="hyper"),
])
def test_parameter_counts_without_torch_match_the_built_encoding(config):
    encoding = build_encoding(config)
    assert parameter_counts(config) == (encoding.genome_size, encoding.architecture.num_params)
