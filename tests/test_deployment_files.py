"""The compose file and Dockerfile name commands and settings that exist (Docker cannot run
on the development machines), and what a clean clone needs is not ignored."""

import subprocess
from pathlib import Path

import pytest
import yaml

from backend.settings import Settings
from worker.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def _setting_names() -> set[str]:
    names = set()
    for name, field in Settings.model_fields.items():
        alias = field.validation_alias
        names.add((alias if isinstance(alias, str) else name).upper())
    return names


def test_compose_has_the_distributed_services():
    assert {"postgres", "redis", "api", "worker"} <= set(COMPOSE["services"])
    assert COMPOSE["services"]["worker"]["deploy"]["replicas"] >= 2


def test_every_built_service_runs_a_valid_hne_command():
    for _name, service in COMPOSE["services"].items():
        if service.get("build") == ".":
            build_parser().parse_args(service["command"])  # exits on an unknown verb or flag


def test_every_environment_variable_of_our_services_is_a_setting():
    known = _setting_names()
    for name, service in COMPOSE["services"].items():
        if service.get("build") == ".":
            assert set(service.get("environment", {})) <= known, name


def test_dockerfile_installs_the_pinned_torch_and_runs_hne():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert '"torch==2.13.0"' in dockerfile
    assert 'ENTRYPOINT ["hne"]' in dockerfile


def test_makefile_pins_the_same_torch_as_the_project_and_up_runs_hne_up():
    makefile = (ROOT / "Makefile").read_text()
    assert "torch==2.13.0" in makefile and "hne up" in makefile
    assert '"torch==2.13.0"' in (ROOT / "pyproject.toml").read_text()


def test_the_image_carries_the_dashboard_and_tells_the_api_where_it_is():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "COPY frontend ./frontend" in dockerfile
    assert "ENV HNE_FRONTEND_DIR=/app/frontend" in dockerfile
    assert "HNE_FRONTEND_DIR" in _setting_names()


def test_no_fixture_is_hidden_from_git_by_an_ignore_rule():
    """A fixture written under an ignored path (``runs/`` once swallowed the recorded runs)
    passes locally and is missing from every clean clone."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: nothing can be ignored")
    fixtures = [str(p.relative_to(ROOT)) for p in (ROOT / "tests" / "fixtures").rglob("*")
                if p.is_file()]
    ignored = subprocess.run(["git", "check-ignore", "--no-index", *fixtures], cwd=ROOT,
                             capture_output=True, text=True)
    assert fixtures and ignored.stdout.split() == []
