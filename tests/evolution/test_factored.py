"""HNE's factored forward (worker/evolution/factored.py): the generated dense layers applied
through H's factors equal the materialised layers within float rounding, bit-stably per row,
and only runs that ask for it (new ones) get it.

``python -m tests.evolution.test_factored`` records this CPU vendor's digest of the forward's
bits in tests/fixtures/factored_forward.json (only on purpose: a change to them is a new
``hyper.forward`` value, not an edit)."""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.factories import make_atari_config, make_config, make_genome
from worker.evolution.config import RunConfig, upgrade_stored
from worker.evolution.encoding import build_encoding
from worker.evolution.evaluation import Evaluator
from worker.evolution.factored import COLS, ROWS
from worker.numerics import cpu_model as numerics_cpu_model
from worker.numerics import cpu_vendor

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "factored_forward.json"

LUNAR = {"env": {"id": "LunarLander-v3"}}


def _hne(factory, form: str, forward: str, **overrides) -> RunConfig:
    return factory(encoding="hyper", numerics="fp32",
                   hyper={"form": form, "forward": forward}, **overrides)


def _outputs(config: RunConfig, genomes, observations: np.ndarray) -> torch.Tensor:
    evaluator = Evaluator(config, cache_bytes=0)
    params = evaluator.decoder.forward_params(genomes)
    batch = evaluator.policy_batch(len(genomes))
    for row in range(len(genomes)):
        batch.set_row(row, params[row])
    return batch.forward(observations)


def _observations(config: RunConfig, rows: int) -> np.ndarray:
    shape = build_encoding(config).architecture.observation_shape
    rng = np.random.default_rng(3)
    if len(shape) == 3:
        return rng.integers(0, 256, (rows, *shape), dtype=np.uint8)
    return rng.normal(size=(rows, *shape)).astype(np.float32)


def _genomes(rows: int):
    return [make_genome(init_seed=10 + r, mutations=2, sigma=0.02, target="z" if r % 2 else "H")
            for r in range(rows)]


@pytest.mark.parametrize("form", ["linear", "tanh", "relu"])
@pytest.mark.parametrize("factory", [make_atari_config, make_config,
                                     lambda **o: make_config(**LUNAR, **o)],
                         ids=["nature-dqn", "cartpole-mlp", "lunarlander-mlp"])
def test_the_factored_forward_equals_the_materialised_one_within_float_rounding(factory, form):
    factored, materialised = _hne(factory, form, "factored"), _hne(factory, form, "materialised")
    genomes = _genomes(5)
    observations = _observations(factored, 5)
    fast = _outputs(factored, genomes, observations)
    slow = _outputs(materialised, genomes, observations)
    assert build_encoding(factored).factored, "some layer must be factored"
    assert not build_encoding(materialised).factored
    torch.testing.assert_close(fast, slow, rtol=1e-4, atol=1e-5 * float(slow.abs().max()))


def test_both_layer_shapes_are_factored_and_a_layer_that_divides_neither_way_is_not():
    """Nature-DQN: dense 3136x512 in chunks of 256 ('cols'), its 512x18 head neither way;
    LunarLander's MLP: 64-wide layers by columns, the 4-action head by rows."""
    atari = build_encoding(_hne(make_atari_config, "linear", "factored"))
    assert {i: f.mode for i, f in atari.factored.items()} == {3: COLS}
    assert atari.forward_size < atari.architecture.num_params / 5
    lunar = build_encoding(_hne(lambda **o: make_config(**LUNAR, **o), "linear", "factored"))
    modes = {i: f.mode for i, f in lunar.factored.items()}
    assert modes[len(lunar.architecture.layers) - 1] == ROWS and COLS in modes.values()


@pytest.mark.parametrize("factory", [make_atari_config, make_config],
                         ids=["nature-dqn", "cartpole-mlp"])
def test_a_factored_rows_bits_do_not_depend_on_its_batch_or_position(factory):
    config = _hne(factory, "linear", "factored")
    genomes = _genomes(6)
    observations = _observations(config, 6)
    together = _outputs(config, genomes, observations)
    for row in (0, 3, 5):
        alone = _outputs(config, [genomes[row]], observations[row:row + 1])
        assert torch.equal(alone[0], together[row])
    reversed_rows = _outputs(config, genomes[::-1], observations[::-1].copy())
    assert torch.equal(reversed_rows.flip(0), together)


def test_a_stored_hne_config_without_the_field_stays_materialised_and_new_ones_factor():
    stored = make_config(encoding="hyper").model_dump(mode="json")
    del stored["hyper"]["forward"]
    assert RunConfig.model_validate(upgrade_stored(stored)).hyper.forward == "materialised"
    assert make_config(encoding="hyper").hyper.forward == "factored"


def test_a_factored_runs_returns_do_not_depend_on_its_chunks_or_slots():
    """Returns are a function of the genome and seed whatever the chunk (here: two chunk
    shapes and slot counts), as for every other forward."""
    config = _hne(make_config, "linear", "factored", eval_slots=3)
    genomes = _genomes(4)
    seeds = [[100 + r, 200 + r] for r in range(4)]
    whole = Evaluator(config).evaluate(genomes, seeds).returns
    wide = Evaluator(config.with_overrides({"eval_slots": 8}))
    parts = [wide.evaluate([g], [s]).returns[0] for g, s in zip(genomes, seeds, strict=True)]
    assert whole == parts


def _forward_digest() -> str:
    """The bits of factored forwards: Nature-DQN and LunarLander policies, 6 rows each."""
    digest = hashlib.sha256()
    for factory in (make_atari_config, lambda **o: make_config(**LUNAR, **o)):
        config = _hne(factory, "linear", "factored")
        out = _outputs(config, _genomes(6), _observations(config, 6))
        digest.update(out.numpy().astype("<f4").tobytes())
    return digest.hexdigest()


def cpu_model() -> str:
    """The CPU's vendor, family and model: the factored forward's bits differ between two AMD
    EPYC models of the same AVX2 profile (seen 2026-12-21: the digest recorded on one failed
    on family 25 model 1; 2026-12-24: family 26 model 2 has its own), so a digest is kept per
    model, not per vendor."""
    return f"{cpu_vendor()} {numerics_cpu_model()}"


def test_the_factored_forward_keeps_the_bits_it_was_recorded_with():
    """Stored results are forever: a factored run replays with these bits on the CPU model it
    was recorded on (BLAS kernels round by CPU model: each model has its own digest)."""
    recorded = json.loads(FIXTURE.read_text())["sha256"]
    if cpu_model() not in recorded:
        pytest.skip(f"recorded on {', '.join(recorded)} only; this CPU is {cpu_model()}")
    assert _forward_digest() == recorded[cpu_model()]


if __name__ == "__main__":
    fixture = json.loads(FIXTURE.read_text()) if FIXTURE.exists() else {"sha256": {}}
    fixture["sha256"][cpu_model()] = _forward_digest()
    fixture["how"] = "python -m tests.evolution.test_factored, on a CPU of each model"
    FIXTURE.write_text(json.dumps(fixture, indent=1) + "\n")
    sys.exit(0)
