"""harness/history.check: the checker that tests/worker/test_hosts.py trusts must find each
kind of violation in a recorded history, and nothing in a clean one."""

from __future__ import annotations

from harness.history import Event, check


def _history(generations: int = 3, chunks: dict[str, int] | None = None) -> list[Event]:
    """What a clean run records: each phase entered, its chunks accepted, then the next."""
    chunks = chunks or {"evaluate": 4, "validate": 2}
    events: list[Event] = []

    def add(kind, generation, phase=None, chunk=None, worker=None):
        events.append(Event(len(events) + 1, kind, generation, phase, chunk, worker))

    for generation in range(generations):
        for phase in ("evaluate", "validate"):
            add("advance", generation, phase)
            for chunk in range(chunks[phase]):
                add("chunk", generation, phase, chunk, f"host{chunk % 3 + 1}-1-a")
        add("generation", generation)
    add("advance", generations, "evaluate")
    return events


def _renumbered(events: list[Event]) -> list[Event]:
    return [Event(k + 1, e.kind, e.generation, e.phase, e.chunk, e.worker)
            for k, e in enumerate(events)]


def test_a_clean_history_has_no_violations():
    assert check(_history()).violations == []


def test_a_chunk_stored_again_after_its_phase_ended_is_duplicated_and_late():
    events = _history()
    events.append(Event(len(events) + 1, "chunk", 1, "evaluate", 2, "host2-9-woken"))
    found = check(events)
    assert found.duplicated == ["chunk (1, 'evaluate', 2) accepted 2 times"]
    assert found.late == ["chunk (1, 'evaluate', 2) accepted (from host2-9-woken) after its "
                          "phase ended"]
    assert found.lost == [] and found.order == []


def test_a_phase_left_without_one_of_its_chunks_lost_it():
    events = _renumbered([e for e in _history() if (e.kind, e.generation, e.phase, e.chunk)
                          != ("chunk", 2, "evaluate", 1)])
    assert check(events).lost == ["phase (2, 'evaluate') left with chunks [0, 2, 3] of 4"]
    assert check(events).duplicated == []


def test_a_phase_entered_twice_or_a_generation_stored_twice_is_out_of_order():
    events = _history()
    events += [Event(len(events) + 1, "advance", 2, "validate", None, None),
               Event(len(events) + 2, "generation", 2, None, None, None)]
    found = check(events)
    assert "phase (2, 'validate') entered 2 times" in found.order
    assert any(v.startswith("phases entered out of order") for v in found.order)
    assert any(v.startswith("generations stored as [0, 1, 2, 2]") for v in found.order)
