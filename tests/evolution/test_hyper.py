"""HNE: the hypernetwork encoding (genome = H + z), its scales and its decoding."""

import math

import pytest
import torch

from tests.factories import make_atari_config, make_config, make_genome
from worker.evolution import loop, seeding
from worker.evolution.decoding import Decoder, ParameterCache
from worker.evolution.encoding import build_encoding
from worker.evolution.genome import Genome
from worker.evolution.hyper import GENERATION_BATCH, HyperEncoding


def _hyper_config(**overrides):
    return make_config(encoding="hyper", **overrides)


def test_genome_holds_h_direct_biases_and_one_z_per_chunk():
    encoding = build_encoding(_hyper_config(hyper={"sizing": "explicit", "chunk_size": 64,
                                                   "z_dim": 8, "hidden_sizes": [16]}))
    # 4-64-64-2 MLP: weight tensors of 256, 4096 and 128 values → 4 + 64 + 2 chunks of 64.
    assert encoding.n_chunks == 70
    h = (8 * 16 + 16) + (16 * 64 + 64)
    assert encoding.h_size == h and encoding.direct_size == 64 + 64 + 2
    assert encoding.genome_size == h + 130 + 70 * 8
    targets = encoding.targets
    assert targets["H"] == slice(0, h + 130)
    assert targets["z"] == slice(h + 130, encoding.genome_size)


def test_default_hne_genome_is_at_least_5x_smaller_than_the_nature_dqn():
    encoding = build_encoding(make_atari_config(encoding="hyper"))
    assert encoding.architecture.num_params == 1_693_362
    assert encoding.architecture.num_params / encoding.genome_size >= 5


@pytest.mark.parametrize("factory", [_hyper_config,
                                     lambda **kw: make_atari_config(encoding="hyper", **kw)])
def test_auto_scale_matches_each_layers_direct_init_std_at_initialisation(factory):
    config = factory()
    decoder = Decoder(build_encoding(config))
    arch = decoder.encoding.architecture
    params = decoder.policy_params([Genome(seed) for seed in (1, 2, 3, 4, 5)])
    for layer, (w0, b0, _end) in zip(arch.layers, arch.offsets(), strict=True):
        for row in params:
            ratio = float(row[w0:b0].std()) / layer.init_std
            assert 0.5 <= ratio <= 2.0, (layer.name, ratio)


def test_constant_scale_multiplies_every_layer_by_the_one_constant():
    config = _hyper_config(hyper={"scale_mode": "constant", "scale_constant": 3.0})
    decoder = Decoder(build_encoding(config))
    assert decoder.scales(Genome(4)).tolist() == [3.0, 3.0, 3.0]
    unscaled = decoder.encoding._generate(decoder.decode(Genome(4)).unsqueeze(0))[0]
    params = decoder.policy_params([Genome(4)])[0]
    piece = decoder.encoding.pieces[1]
    start = piece.first_chunk * decoder.encoding.layout.chunk_size
    assert torch.equal(params[piece.policy_start:piece.policy_start + piece.size],
                       unscaled[start:start + piece.size] * 3.0)


def test_scales_are_derived_from_the_init_seed_and_never_evolved():
    decoder = Decoder(build_encoding(_hyper_config()))
    child = make_genome(9, mutations=6, target="z").mutate(3, 0.05, "H")
    assert torch.equal(decoder.scales(child), decoder.scales(Genome(9)))
    assert not torch.equal(decoder.scales(Genome(10)), decoder.scales(Genome(9)))


class _LiveHyperPopulation:
    """An independent, in-memory evolution: H and z tensors are kept and mutated in place of
    seed lists, the way the paper's code evolved them. Only the noise draws are shared."""

    def __init__(self, encoding: HyperEncoding, init_seed: int) -> None:
        self.encoding = encoding
        vector = encoding.init_vector(torch.Generator().manual_seed(init_seed))
        self.h = vector[encoding.targets["H"]].clone()
        self.z = vector[encoding.targets["z"]].clone()
        self.original_z = self.z.clone()

    def mutate(self, seed: int, sigma: float, target: str) -> None:
        part = self.z if target == "z" else self.h
        noise = torch.randn(part.numel(), generator=torch.Generator().manual_seed(seed))
        part += noise * sigma

    def vector(self) -> torch.Tensor:
        return torch.cat([self.h, self.z])


def test_live_evolved_parameters_equal_those_decoded_from_the_seed_list():
    config = _hyper_config(hyper={"sigma_h": 0.02, "sigma_z": 0.1})
    encoding = build_encoding(config)
    live = _LiveHyperPopulation(encoding, init_seed=77)
    genome = Genome(77)
    for generation in range(60):  # one lineage, both targets, as the GA would draw them
        target = "z" if seeding.bernoulli(1, "hyper-target", 0.5, generation, 0) else "H"
        sigma = 0.1 if target == "z" else 0.02
        seed = seeding.derive_seed(1, "mutation", generation, 0)
        live.mutate(seed, sigma, target)
        genome = genome.mutate(seed, sigma, target)
    assert {m.target for m in genome.mutations} == {"H", "z"}
    decoded = Decoder(encoding, cache=None).decode(Genome.from_json(genome.to_json()))
    assert torch.equal(decoded, live.vector())
    scales = Decoder(encoding).scales(genome).unsqueeze(0)
    assert torch.equal(encoding.policy_params(decoded.unsqueeze(0), scales),
                       encoding.policy_params(live.vector().unsqueeze(0), scales))


def test_the_papers_z_bug_would_be_caught():
    # Saving the evolved z and replaying the mutations on it again (the paper's bug) gives
    # other parameters than the seed list: the equality above is a test that can fail.
    config = _hyper_config()
    encoding = build_encoding(config)
    live = _LiveHyperPopulation(encoding, init_seed=5)
    genome = Genome(5)
    for i in range(5):
        live.mutate(100 + i, 0.05, "z")
        genome = genome.mutate(100 + i, 0.05, "z")
    buggy = _LiveHyperPopulation(encoding, init_seed=5)
    buggy.z = live.z.clone()  # "saved" evolved z
    for m in genome.mutations:
        buggy.mutate(m.seed, m.sigma, m.target)
    decoded = Decoder(encoding, cache=None).decode(genome)
    assert torch.equal(decoded, live.vector())
    assert not torch.equal(decoded, buggy.vector())


def test_cache_on_and_off_decode_identical_hne_parameters():
    encoding = build_encoding(_hyper_config())
    cached = Decoder(encoding, ParameterCache(1 << 28))
    lineage = [Genome(3)]
    for i in range(20):
        lineage.append(lineage[-1].mutate(500 + i, 0.05, "z" if i % 3 else "H"))
    for genome in lineage:
        assert torch.equal(cached.policy_params([genome]),
                           Decoder(encoding, None).policy_params([genome]))


def test_batched_generation_equals_one_genome_at_a_time(monkeypatch):
    encoding = build_encoding(_hyper_config())
    decoder = Decoder(encoding)
    genomes = [make_genome(i, mutations=i % 4, target="z") for i in range(19)]
    for genome in genomes:
        decoder.scales(genome)  # derived once per lineage (one pass each), then cached
    calls = []
    original = HyperEncoding._generate

    def counting(self, vectors):
        calls.append(vectors.shape[0])
        return original(self, vectors)

    monkeypatch.setattr(HyperEncoding, "_generate", counting)
    together = decoder.policy_params(genomes)
    assert calls == [GENERATION_BATCH, GENERATION_BATCH, 19 - 2 * GENERATION_BATCH]
    for i, genome in enumerate(genomes):
        assert torch.equal(decoder.policy_params([genome])[0], together[i])


def test_ga_records_h_and_z_mutations_with_their_own_sigmas():
    config = _hyper_config(seed=3, max_generations=3, hyper={"sigma_h": 0.01, "sigma_z": 0.2})
    reports = list(loop.run(config))
    elite = Genome.from_dict(reports[-1].elite)
    from worker.evolution.algorithms import build_algorithm

    algorithm = build_algorithm(config)
    children = [algorithm._child([elite], 7, i) for i in range(1, 200)]
    sigmas = {(c.mutations[-1].target, c.mutations[-1].sigma) for c in children}
    assert sigmas == {("H", 0.01), ("z", 0.2)}
    share = sum(c.mutations[-1].target == "z" for c in children) / len(children)
    assert 0.35 < share < 0.65
    only_h = build_algorithm(_hyper_config(hyper={"z_mutation_prob": 0.0}))
    assert {only_h._child([elite], 1, i).mutations[-1].target for i in range(50)} == {"H"}


def test_hne_genome_json_round_trips_with_its_targets():
    genome = make_genome(2, mutations=3, target="z").mutate(9, 0.01, "H")
    again = Genome.from_json(genome.to_json())
    assert again == genome and [m.target for m in again.mutations] == ["z", "z", "z", "H"]


def test_reports_carry_scales_parameter_counts_and_weight_statistics():
    config = _hyper_config(seed=2, max_generations=2)
    first, second = list(loop.run(config))
    encoding = build_encoding(config)
    assert (first.genome_size, first.policy_params) == (encoding.genome_size, 4610)
    assert set(first.layer_scales) == {"fc1.weight", "fc2.weight", "out.weight"}
    assert [s.name for s in first.weight_stats] == ["fc1", "fc2", "out"]
    assert [s.name for s in first.genome_stats] == ["H", "z"]
    assert [s.name for s in first.direct_init_stats] == ["fc1", "fc2", "out"]
    assert second.direct_init_stats == []
    for stats in first.weight_stats + first.genome_stats + first.direct_init_stats:
        assert sum(stats.hist_counts) + stats.underflow + stats.overflow == stats.count
        assert stats.min <= stats.quantiles["q50"] <= stats.max
    fc1 = first.weight_stats[0]
    assert math.isclose(fc1.hist_high, 4 * 0.5) and fc1.hist_low == -fc1.hist_high


def test_direct_runs_report_layer_stats_and_no_hne_parts():
    first = next(iter(loop.run(make_config(max_generations=1))))
    assert first.layer_scales == {} and first.genome_stats == []
    assert [s.name for s in first.weight_stats] == ["fc1", "fc2", "out"]
    assert first.genome_size == first.policy_params
