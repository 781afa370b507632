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


# The engine's torch-free modules: all that the backend may import from worker/.
TORCH_FREE = {f"worker.evolution.{m}" for m in (
    "architecture", "config", "cost", "elite_file", "environments", "episode_priors",
    "exceptions", "genome", "hyper_layout", "lineage", "presets", "registry", "reports",
    "seeding", "selection", "sizes", "observation_norm", "atari_games", "identity",
    "episode_seeds")}
# ...but one: the safetensors download decodes an elite in the API (torch, imported lazily
# inside that route only).
DECODES = {("api/routes/elites.py", "worker.evolution.decoding"),
           ("api/routes/elites.py", "worker.evolution.encoding"),
           ("api/routes/elites.py", "worker.evolution.export")}


def _worker_imports(path: Path) -> set[str]:
    """Every module of worker/ that ``path`` imports, at the top or inside a function."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return {name for name in found if name == "worker" or name.startswith("worker.")}


def test_backend_imports_from_worker_only_the_engines_torch_free_modules():
    offenders = sorted(
        (str(path.relative_to(BACKEND)), name) for path in BACKEND.rglob("*.py")
        for name in _worker_imports(path)
        if name not in TORCH_FREE and (str(path.relative_to(BACKEND)), name) not in DECODES)
    assert offenders == []  # worker.tasks and worker.replaying included: jobs go by name


def test_the_engine_modules_the_backend_imports_load_neither_torch_nor_gymnasium():
    code = "\n".join([*(f"import {m}" for m in sorted(TORCH_FREE)), "import sys",
                      "print(sorted(m for m in ('torch', 'gymnasium') if m in sys.modules))"])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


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
