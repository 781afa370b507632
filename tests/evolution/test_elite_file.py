"""worker/evolution/elite_file.py: the elite document a download or `hne evolve` writes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.factories import make_config, make_genome
from worker.evolution.elite_file import EliteDocument, RecordedEpisodes, load_elite
from worker.evolution.exceptions import GenomeFormatError, MissingCheckpointError
from worker.evolution.genome import Genome

FIXTURES = Path(__file__).parents[1] / "fixtures" / "elites"


def _document(**extra) -> EliteDocument:
    return EliteDocument(config=make_config(), genome=make_genome(3, mutations=2).to_dict(),
                         generation=4, validation=RecordedEpisodes(seeds=[1, 2],
                                                                   returns=[10.0, 12.0]),
                         **extra)


def test_a_document_round_trips_through_its_json():
    document = _document(genome_size=4610, policy_params=4610)
    assert load_elite(document.model_dump_json()) == document


def test_a_document_written_before_the_size_fields_still_loads():
    for path in FIXTURES.glob("hne-*.json"):
        data = json.loads(path.read_text())
        assert "genome_size" not in data
        document = load_elite(path.read_text())
        assert document.genome_size is None and document.policy_params is None


@pytest.mark.parametrize(("change", "field"), [
    ({"format": "other"}, "elite.format"),
    ({"version": 2}, "elite.version"),
    ({"generation": "x"}, "elite.generation"),
    ({"config": {"sigma": -1}}, "elite.config.sigma"),
    ({"surplus": 1}, "elite.surplus"),
])
def test_a_bad_document_is_refused_naming_the_field(change, field):
    data = json.loads(_document().model_dump_json())
    for key, value in change.items():
        data[key] = {**data[key], **value} if isinstance(value, dict) else value
    with pytest.raises(GenomeFormatError) as error:
        load_elite(json.dumps(data))
    assert str(error.value).startswith(f"{field}:"), str(error.value)


def test_text_that_is_not_json_is_refused():
    with pytest.raises(GenomeFormatError, match="elite: not valid JSON"):
        load_elite("{not json")


def test_an_es_elite_carries_its_mean_and_is_refused_without_it_or_with_other_bytes(tmp_path):
    """An ES genome starts from a dense mean: the document carries it (base64 under its
    digest), so it decodes alone; a seed-list document has no 'checkpoints' key at all."""
    import torch

    from worker.evolution.checkpoints import MemoryCheckpoints, to_bytes
    from worker.evolution.elite_file import embed

    store = MemoryCheckpoints()
    mean = torch.arange(6, dtype=torch.float32)
    digest = store.put(mean)
    genome = Genome(1, (), digest).mutate(5, -0.1, "theta")
    document = EliteDocument(config=make_config(algorithm="es"), genome=genome.to_dict(),
                             checkpoints=embed(store.blobs), generation=0,
                             validation=RecordedEpisodes(seeds=[1], returns=[9.0]))
    loaded = load_elite(document.model_dump_json())
    assert torch.equal(loaded.checkpoint_store().get(digest), mean)
    assert "checkpoints" not in json.loads(EliteDocument(
        config=make_config(), genome=make_genome().to_dict(), generation=0,
        validation=RecordedEpisodes(seeds=[1], returns=[9.0])).model_dump_json())
    bare = json.loads(document.model_dump_json())
    bare.pop("checkpoints")
    with pytest.raises(GenomeFormatError, match=r"elite\.checkpoints"):
        load_elite(json.dumps(bare))
    other = {**bare, "checkpoints": embed({digest: to_bytes(mean + 1)})}
    with pytest.raises(MissingCheckpointError, match="do not match"):
        load_elite(json.dumps(other)).checkpoint_store().get(digest)
