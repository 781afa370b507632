"""The forms of H, automatic sizing, and HNE results stored before either existed."""

from __future__ import annotations

import hashlib
import json
import statistics
from pathlib import Path

import pytest

from tests.factories import make_atari_config, make_config
from worker.evolution.architecture import build_architecture
from worker.evolution.config import LEGACY_HYPER, RunConfig, upgrade_stored
from worker.evolution.decoding import Decoder
from worker.evolution.elite_file import load_elite
from worker.evolution.encoding import build_encoding
from worker.evolution.environments import ENVIRONMENTS
from worker.evolution.evaluation import Evaluator
from worker.evolution.genome import Genome
from worker.evolution.hyper_layout import AUTO_RATIO, HyperLayout
from worker.evolution.init_diagnostics import chunk_correlation
from worker.numerics import cpu_vendor

FIXTURES = Path(__file__).parents[1] / "fixtures" / "elites"
SEEDS = range(5)
# The mean correlation over a layer's pairs of chunks has a spread of about 1/(sqrt(2) (n-1))
# for n chunks spanning a few directions (the linear form): only layers of 16 chunks or more
# are judged, where that spread is below 0.05 (LunarLander's 4-action output layer has 8).
MIN_CHUNKS = 16


def _median_correlations(config: RunConfig) -> list[float]:
    """Per layer of at least MIN_CHUNKS chunks: the median over SEEDS of its chunks'
    mean pairwise correlation at initialisation."""
    encoding = build_encoding(config)
    chunk = encoding.layout.chunk_size
    params = Decoder(encoding).policy_params([Genome(seed) for seed in SEEDS])
    layers = [(w0, b0) for w0, b0, _ in encoding.architecture.offsets()
              if (b0 - w0) // chunk >= MIN_CHUNKS]
    return [statistics.median(chunk_correlation(row[w0:b0], chunk) for row in params)
            for w0, b0 in layers]


POLICIES = {"Nature-DQN": lambda **kw: make_atari_config(encoding="hyper", **kw),
            "LunarLander MLP": lambda **kw: make_config(encoding="hyper",
                                                        env={"id": "LunarLander-v3"}, **kw)}


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("form", ["linear", "tanh"])
def test_uncorrelated_forms_start_with_chunks_that_do_not_correlate(policy, form):
    medians = _median_correlations(POLICIES[policy](hyper={"form": form}))
    assert medians and all(abs(m) <= 0.05 for m in medians), medians


@pytest.mark.parametrize("policy", POLICIES)
def test_the_relu_form_starts_with_chunks_that_correlate_about_a_half(policy):
    # At the paper's sizes, as every HNE run made before hyper.form existed.
    medians = _median_correlations(POLICIES[policy](hyper=LEGACY_HYPER))
    assert all(0.4 <= m <= 0.6 for m in medians), medians


def test_new_configs_get_the_linear_form_sized_automatically():
    hyper = make_config(encoding="hyper").hyper
    assert (hyper.form, hyper.sizing, hyper.z_dim) == ("linear", "auto", None)


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
def test_auto_sizing_makes_every_default_policy_at_least_4x_larger_than_its_genome(env_id):
    config = make_config(encoding="hyper", env={"id": env_id})
    architecture = build_architecture(config)
    layout = HyperLayout(architecture, config.hyper)
    assert layout.genome_size * AUTO_RATIO <= architecture.num_params, layout.describe()


def test_auto_sizing_gives_the_nature_dqn_the_papers_hypernetwork():
    layout = build_encoding(make_atari_config(encoding="hyper")).layout
    assert (layout.z_dim, layout.hidden_sizes, layout.chunk_size) == (32, (128, 128), 256)


def test_sizes_set_with_auto_sizing_are_refused_naming_the_field():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="chosen by sizing 'auto'") as info:
        RunConfig.model_validate({"encoding": "hyper", "hyper": {"z_dim": 8}})
    assert [e["loc"] for e in info.value.errors()] == [("hyper", "z_dim")]
    explicit = RunConfig.model_validate({"encoding": "hyper",
                                         "hyper": {"sizing": "explicit", "z_dim": 8}})
    assert build_encoding(explicit).layout.z_dim == 8


def test_a_config_stored_before_forms_existed_reads_as_the_relu_form_at_its_sizes():
    stored = json.loads((FIXTURES / "hne-lunarlander-relu.json").read_text())["config"]
    assert "form" not in stored["hyper"] and "sizing" not in stored["hyper"]
    config = RunConfig.from_stored(stored)
    assert (config.hyper.form, config.hyper.sizing, config.hyper.z_dim) == (
        "relu", "explicit", 32)
    assert upgrade_stored(config.model_dump(mode="json")) == config.model_dump(mode="json")


@pytest.mark.parametrize("name", ["hne-lunarlander-relu.json", "hne-frostbite-relu.json"])
def test_elites_written_before_forms_existed_decode_and_replay_bit_exactly(name):
    """Written by the code of commit 251536d (``hne evolve``) on an Intel Xeon; digests.json
    holds the SHA-256 of the policy weights decoded from each, per CPU vendor: MKL rounds the
    hypernetwork's matrix products differently on AMD (worker/numerics.py)."""
    document = load_elite((FIXTURES / name).read_bytes())
    digest = json.loads((FIXTURES / "digests.json").read_text())[name]
    vendor = cpu_vendor()
    if vendor not in digest["sha256"]:
        pytest.skip(f"no digest recorded for a {vendor} CPU")
    evaluator = Evaluator(document.config, cache_bytes=0)
    params = evaluator.decoder.policy_params([document.genome_object()])[0]
    assert params.numel() == digest["policy_params"]
    assert hashlib.sha256(params.contiguous().numpy().tobytes()).hexdigest() == \
        digest["sha256"][vendor]
    replayed = evaluator.evaluate([document.genome_object()], [document.validation.seeds])
    assert replayed.returns[0] == document.validation.returns
