"""`hne evolve` and `hne replay` as a user runs them: in a subprocess; and the package of verbs."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HNE = [sys.executable, "-m", "worker.cli"]


def _hne(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*HNE, *args], capture_output=True, text=True, timeout=300)


def test_evolve_writes_reports_and_an_elite_that_replays_to_its_recorded_returns(tmp_path: Path):
    out = tmp_path / "run"
    done = _hne("evolve", "--env", "CartPole-v1", "--algorithm", "ga", "--seed", "1",
                "--generations", "3", "--population", "16", "--truncation", "4",
                "--validation-episodes", "6", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "GA on CartPole-v1, direct encoding, N=16, T=4, sigma=" in done.stdout
    lines = (out / "generations.jsonl").read_text().splitlines()
    assert [json.loads(line)["generation"] for line in lines] == [0, 1, 2]
    elite = json.loads((out / "elite.json").read_text())
    assert elite["format"] == "hne-elite" and elite["genome"]["format"] == "hne-genome"
    assert elite["genome"] == json.loads(lines[-1])["elite"]
    replay = _hne("replay", str(out / "elite.json"))
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert "matches the recorded validation returns" in replay.stdout
    explicit = _hne("replay", str(out / "elite.json"), "--seeds",
                    ",".join(str(s) for s in elite["validation"]["seeds"][:2]))
    returns = [float(line.rsplit(" ", 1)[1]) for line in explicit.stdout.splitlines()[:2]]
    assert returns == elite["validation"]["returns"][:2]


def test_evolve_names_the_settings_its_algorithm_reads(tmp_path: Path):
    """An ES run's noise is es.sigma, and it has no truncation: its header says so."""
    done = _hne("evolve", "--env", "CartPole-v1", "--algorithm", "es", "--es-sigma", "0.1",
                "--generations", "1", "--population", "12", "--validation-episodes", "2",
                "--out", str(tmp_path / "es"))
    assert done.returncode == 0, done.stderr
    assert "ES on CartPole-v1, direct encoding, N=12, noise=0.1, Adam 0.01, seed=0" in done.stdout


def test_evolve_probes_generation_0_and_warns_of_a_relu_hypernetworks_repeated_chunks(
        tmp_path: Path):
    config = tmp_path / "relu.json"
    config.write_text(json.dumps({"encoding": "hyper", "env": {"id": "LunarLander-v3"},
                                  "hyper": {"form": "relu", "sizing": "explicit"}}))
    out = tmp_path / "run"
    done = _hne("evolve", "--config", str(config), "--generations", "1", "--population", "8",
                "--truncation", "2", "--elite-candidates", "2", "--validation-episodes", "2",
                "--quiet", "--out", str(out))
    assert done.returncode == 0, done.stderr
    probe = json.loads((out / "initial_policies.json").read_text())
    assert [layer["name"] for layer in probe["layers"]] == ["fc1", "fc2", "out"]
    assert probe["layers"][0]["chunk_correlation"] > 0.4
    assert "warning: initial_policies: the chunks of layer(s) fc1, fc2" in done.stderr
    assert set(probe["mutation_steps"]["ratio"]) == {"H", "z"}  # and said in a line:
    assert "one mutation moves a layer (median ||dW||/||W||): DNE-equivalent" in done.stderr
    elite = json.loads((out / "elite.json").read_text())
    assert (elite["genome_size"], elite["policy_params"]) == (54_500, 4_996)
    assert "warning: hyper: the genome (54,500 parameters) is larger" in done.stderr


@pytest.mark.parametrize("algorithm", [
    ["--truncation", "5"],
    # ES: the resumed state names its mean and Adam moments by digest, in DIR/checkpoints.
    ["--algorithm", "es", "--es-sigma", "0.1", "--es-learning-rate", "0.05"],
], ids=["ga", "es"])
def test_run_killed_mid_way_resumes_to_results_identical_to_an_uninterrupted_one(
        tmp_path: Path, algorithm: list[str]):
    args = ["--seed", "3", "--population", "24", *algorithm, "--validation-episodes",
            "10", "--generations", "8", "--quiet"]
    reference = tmp_path / "reference"
    assert _hne("evolve", *args, "--out", str(reference)).returncode == 0
    killed = tmp_path / "killed"
    process = subprocess.Popen([*HNE, "evolve", *args, "--out", str(killed)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    reports = killed / "generations.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if reports.exists() and len(reports.read_text().splitlines()) >= 2:
            break
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert 2 <= len(reports.read_text().splitlines()) < 8, "the kill came too late to test"
    resumed = _hne("evolve", "--resume", "--quiet", "--out", str(killed))
    assert resumed.returncode == 0, resumed.stderr

    def fields(path):
        return [{k: v for k, v in json.loads(line).items() if not k.endswith("wall_s")}
                for line in (path / "generations.jsonl").read_text().splitlines()]

    assert fields(killed) == fields(reference)
    assert json.loads((killed / "elite.json").read_text()) == json.loads(
        (reference / "elite.json").read_text())


def _hne_elite(out: Path, generations: int, population: int, validation: int) -> dict:
    """An HNE run's elite document, written by ``hne evolve`` into ``out``."""
    done = _hne("evolve", "--encoding", "hyper", "--seed", "2", "--generations",
                str(generations), "--population", str(population), "--truncation", "3",
                "--validation-episodes", str(validation), "--quiet", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return json.loads((out / "elite.json").read_text())


def test_hne_run_writes_an_elite_that_replays_to_its_recorded_returns(tmp_path: Path):
    out = tmp_path / "hne"
    elite = _hne_elite(out, generations=2, population=12, validation=4)
    assert elite["config"]["encoding"] == "hyper"
    replay = _hne("replay", str(out / "elite.json"))
    assert replay.returncode == 0 and "matches the recorded" in replay.stdout, replay.stdout
    assert "note:" not in replay.stdout  # the same machine: nothing in the profile differs


def test_a_replay_on_another_cpu_model_says_its_returns_may_differ(tmp_path: Path):
    from worker.numerics import cpu_model

    out = tmp_path / "hne"
    elite = _hne_elite(out, generations=1, population=6, validation=2)
    assert elite["numerics"]["cpu_model"] == cpu_model()
    elite["numerics"]["cpu_model"] = "family 1 model 1"
    (out / "elite.json").write_text(json.dumps(elite))
    replay = _hne("replay", str(out / "elite.json"))
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert (f"note: recorded with cpu_model family 1 model 1, replayed with {cpu_model()}: "
            "returns may differ") in replay.stdout, replay.stdout


def test_bad_flag_value_is_a_clear_error_naming_the_field(tmp_path: Path):
    done = _hne("evolve", "--sigma", "-1", "--out", str(tmp_path / "x"))
    assert done.returncode == 2 and "sigma" in done.stderr and "Traceback" not in done.stderr
    unknown = _hne("evolve", "--env", "Nope-v0", "--out", str(tmp_path / "y"))
    assert unknown.returncode == 2 and "unknown environment 'Nope-v0'" in unknown.stderr


def test_replay_of_a_malformed_file_is_a_clear_error(tmp_path: Path):
    bad = tmp_path / "elite.json"
    bad.write_text('{"format": "hne-elite", "version": 1, "config": {}, "genome": {}}')
    done = _hne("replay", str(bad))
    assert done.returncode == 2 and "elite." in done.stderr and "Traceback" not in done.stderr


def test_presets_and_envs_are_listed():
    assert "frostbite-paper-dne" in _hne("presets").stdout
    assert "ALE/Frostbite-v5" in _hne("envs").stdout


def test_a_dry_run_prints_the_config_and_its_cost_and_runs_nothing(tmp_path: Path):
    done = _hne("evolve", "--env", "CartPole-v1", "--population", "64",
                "--elite-candidates", "10", "--validation-episodes", "30", "--dry-run")
    assert done.returncode == 0, done.stderr
    config = json.loads(done.stdout.split("\n\n", 1)[0])
    assert (config["elite_candidates"], config["validation_episodes"]) == (10, 30)
    assert "C = 10 elite candidates x E = 30 validation episodes" in done.stdout
    assert "warning: validation_episodes: validation would take" in done.stdout
    sized = _hne("evolve", "--env", "BipedalWalker-v3", "--population", "64", "--dry-run")
    config = json.loads(sized.stdout.split("\n\n", 1)[0])
    assert config["elite_candidates"] == 3 and config["env"]["max_episode_frames"] == 1000
    assert "warning" not in sized.stdout
    assert _hne("evolve", "--env", "CartPole-v1").stderr.startswith("hne: error: --out")
    assert list(tmp_path.iterdir()) == []


def test_each_verb_is_a_module_of_the_cli_package_that_imports_no_other_verb():
    """Issue 34: adding a verb is adding one module (``register`` and ``run``); verbs share
    only ``worker/cli/common.py``, so none drags in another's dependencies or imports back."""
    import argparse
    import ast

    from worker.cli import build_parser, verb_modules

    names = []
    for module in verb_modules():
        verbs = argparse.ArgumentParser().add_subparsers()
        module.register(verbs)
        assert list(verbs.choices) == [module.__name__.rsplit(".", 1)[1]], module.__name__
        names.append(module.__name__.rsplit(".", 1)[1])
        imported = {node.module for node in ast.walk(ast.parse(Path(module.__file__).read_text()))
                    if isinstance(node, ast.ImportFrom) and node.module}
        assert {m for m in imported if m.startswith("worker.cli")} <= {"worker.cli.common"}
    assert {"evolve", "replay", "runs", "serve", "up", "worker"} <= set(names)
    assert build_parser().parse_args(["runs", "show", "3"]).run.__module__ == "worker.cli.runs"
