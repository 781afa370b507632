"""The compose file and Dockerfile name commands that exist (Docker cannot run here)."""

from pathlib import Path

import yaml

from worker.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]


def test_every_compose_service_runs_a_valid_hne_command():
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    assert compose["services"]
    for name, service in compose["services"].items():
        assert service.get("build") == ".", name
        build_parser().parse_args(service["command"])  # exits on an unknown verb or flag


def test_dockerfile_installs_the_pinned_torch_and_runs_hne():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert '"torch==2.13.0"' in dockerfile
    assert 'ENTRYPOINT ["hne"]' in dockerfile


def test_makefile_pins_the_same_torch_as_the_project():
    assert "torch==2.13.0" in (ROOT / "Makefile").read_text()
    assert '"torch==2.13.0"' in (ROOT / "pyproject.toml").read_text()
