import pytest
import torch

from tests.factories import make_config, make_genome
from worker.evolution.decoding import Decoder, ParameterCache
from worker.evolution.encoding import build_encoding
from worker.evolution.exceptions import IncompatibleGenomeError
from worker.evolution.policies import init_std_vector


def _decoder(cache_bytes: int | None = 1 << 26) -> Decoder:
    cache = ParameterCache(cache_bytes) if cache_bytes else None
    return Decoder(build_encoding(make_config()), cache)


def _replay_by_hand(genome, size, std) -> torch.Tensor:
    # The definition in DESIGN.md, written out independently of the decoder.
    g = torch.Generator().manual_seed(genome.init_seed)
    vector = torch.randn(size, generator=g) * std
    for m in genome.mutations:
        noise = torch.randn(size, generator=torch.Generator().manual_seed(m.seed)) * m.sigma
        vector = vector + noise
    return vector


def test_decoding_matches_the_seed_list_definition_bit_for_bit():
    decoder = _decoder(None)
    genome = make_genome(5, mutations=12)
    expected = _replay_by_hand(genome, decoder.encoding.genome_size,
                               init_std_vector(decoder.encoding.architecture))
    assert torch.equal(decoder.decode(genome), expected)


def test_cache_on_and_off_decode_identical_bits():
    cached, uncached = _decoder(), _decoder(None)
    lineage = [make_genome(3)]
    for i in range(30):
        lineage.append(lineage[-1].mutate(1000 + i, 0.05 if i % 2 else 0.01, "theta"))
    for genome in lineage:  # parents first, so the cached decoder builds children incrementally
        assert torch.equal(cached.decode(genome), uncached.decode(genome))
    assert cached.cache.hits >= 29


def test_decoding_the_same_genome_twice_is_deterministic_across_decoders():
    genome = make_genome(8, mutations=5)
    assert torch.equal(_decoder(None).decode(genome), _decoder(None).decode(genome))


def test_child_of_a_cached_parent_costs_one_noise_draw():
    decoder = _decoder()
    parent = make_genome(1, mutations=50)
    decoder.decode(parent)
    hits_before = decoder.cache.hits
    calls = []
    original = torch.randn

    def counting_randn(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    torch.randn = counting_randn
    try:
        decoder.decode(parent.mutate(9, 0.05, "theta"))
    finally:
        torch.randn = original
    assert len(calls) == 1 and decoder.cache.hits == hits_before + 1


def test_cache_stays_within_its_byte_bound_and_evicts_least_recently_used():
    one = _decoder().encoding.genome_size * 4
    decoder = _decoder(cache_bytes=3 * one)
    genomes = [make_genome(i, mutations=1) for i in range(5)]
    for g in genomes[:3]:
        decoder.decode(g)
    decoder.decode(genomes[0])  # touch: now the most recently used
    decoder.decode(genomes[3])
    cache = decoder.cache
    assert cache.bytes <= 3 * one and len(cache) == 3
    assert genomes[0] in cache and genomes[1] not in cache and genomes[3] in cache


def test_unknown_mutation_target_is_a_clear_error():
    with pytest.raises(IncompatibleGenomeError, match="target 'z'"):
        _decoder().decode(make_genome(1, mutations=1, target="z"))
