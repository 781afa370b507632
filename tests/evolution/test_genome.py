import json

import pytest

from tests.factories import make_genome
from worker.evolution.exceptions import GenomeFormatError
from worker.evolution.genome import GENOME_FORMAT_VERSION, Genome


def test_genome_json_round_trips_exactly():
    genome = make_genome(init_seed=2**62 + 5, mutations=7, sigma=0.0051234567890123)
    again = Genome.from_json(genome.to_json())
    assert again == genome and hash(again) == hash(genome)


def test_genome_document_carries_format_version_and_seed_list():
    doc = json.loads(make_genome(3, mutations=2).to_json())
    assert doc["format"] == "hne-genome" and doc["version"] == GENOME_FORMAT_VERSION
    assert doc["init_seed"] == 3
    assert doc["mutations"] == [[100, 0.05, "theta"], [101, 0.05, "theta"]]


def test_a_1000_mutation_genome_stays_small():
    assert len(make_genome(1, mutations=1000).to_json()) < 40_000


def test_mutate_appends_and_parent_removes_the_last_mutation():
    genome = make_genome(1, mutations=2)
    child = genome.mutate(7, 0.1, "theta")
    assert child.parent == genome and len(child) == 3 and len(genome) == 2
    assert Genome(1).parent is None


@pytest.mark.parametrize("document,field", [
    ("[1, 2]", "genome:"),
    ('{"format": "other", "version": 1, "init_seed": 1, "mutations": []}', "genome.format"),
    ('{"format": "hne-genome", "version": 99, "init_seed": 1, "mutations": []}',
     "genome.version"),
    ('{"format": "hne-genome", "version": 1, "init_seed": -1, "mutations": []}',
     "genome.init_seed"),
    ('{"format": "hne-genome", "version": 1, "init_seed": 1, "mutations": [[1, 0.1]]}',
     "genome.mutations[0]"),
    ('{"format": "hne-genome", "version": 1, "init_seed": 1, "mutations": [[1, 0, "theta"]]}',
     "genome.mutations[0].sigma"),
    ('{"format": "hne-genome", "version": 1, "init_seed": 1, "mutations": [[1, true, "theta"]]}',
     "genome.mutations[0].sigma"),
    ('{"format": "hne-genome", "version": 1, "init_seed": 1, "mutations": [], "base": "abc"}',
     "genome.base"),
    ('{"format": "hne-genome", "version": 1, "init_seed": 1, "mutations": [[1.5, 1, "theta"]]}',
     "genome.mutations[0].seed"),
    ('{"format": "hne-genome", "version": 1, "init_seed": true, "mutations": []}',
     "genome.init_seed"),
    ("not json", "genome:"),
])
def test_malformed_genome_documents_are_refused_naming_the_field(document, field):
    with pytest.raises(GenomeFormatError, match=field.replace("[", r"\[").replace("]", r"\]")):
        Genome.from_json(document)


def test_a_genome_starting_from_a_checkpoint_round_trips_and_a_seed_list_has_no_base_key():
    """ES genomes name a dense base by digest; a mirrored mutation has a negative sigma. A
    seed-list document is written exactly as before (no 'base'), so older elites stay byte
    for byte what they were."""
    base = "sha256:" + "ab" * 32
    genome = Genome(7, (), base).mutate(3, -0.02, "theta")
    assert genome.parent == Genome(7, (), base) and genome != Genome(7).mutate(3, -0.02, "theta")
    assert Genome.from_json(genome.to_json()) == genome
    assert genome.to_dict()["base"] == base and genome.to_dict()["mutations"] == [
        [3, -0.02, "theta"]]
    assert "base" not in Genome(7).mutate(3, 0.02, "theta").to_dict()
