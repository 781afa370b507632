"""What the database accepted, recorded as it accepts it, and checked afterwards (after Jepsen's
histories: Kingsbury, https://jepsen.io, whose checkers read a recorded history rather than
trusting the system's own account of itself).

Triggers on a Postgres under test append one row per accepted write to ``hne_history``, in
the writer's own transaction: a write that is rolled back (a refused late chunk, a duplicate)
leaves nothing, a committed one leaves exactly one row. The rows are numbered by a sequence
taken as each write happens, and their clock is the database server's (``clock_timestamp``),
so no worker's clock enters the history.

- ``chunk``: a chunk's results stored (run, generation, phase, chunk, the worker's name);
- ``advance``: a run's state moved to another (generation, phase);
- ``generation``: a generation stored.
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass, field

import psycopg

INSTALL = """
CREATE TABLE IF NOT EXISTS hne_history (
    id bigserial PRIMARY KEY, at timestamptz NOT NULL DEFAULT clock_timestamp(),
    kind text NOT NULL, run_id integer, generation integer, phase text, chunk integer,
    worker text);
CREATE OR REPLACE FUNCTION hne_history_chunk() RETURNS trigger AS $$ BEGIN
    INSERT INTO hne_history (kind, run_id, generation, phase, chunk, worker)
    VALUES ('chunk', NEW.run_id, NEW.generation, NEW.phase, NEW.chunk, NEW.worker);
    RETURN NEW; END $$ LANGUAGE plpgsql;
CREATE OR REPLACE FUNCTION hne_history_advance() RETURNS trigger AS $$ BEGIN
    INSERT INTO hne_history (kind, run_id, generation, phase)
    VALUES ('advance', NEW.id, (NEW.state::json->>'generation')::integer,
            NEW.state::json->>'phase');
    RETURN NEW; END $$ LANGUAGE plpgsql;
CREATE OR REPLACE FUNCTION hne_history_generation() RETURNS trigger AS $$ BEGIN
    INSERT INTO hne_history (kind, run_id, generation) VALUES ('generation', NEW.run_id,
                                                               NEW.index);
    RETURN NEW; END $$ LANGUAGE plpgsql;
CREATE OR REPLACE TRIGGER hne_history_chunk AFTER INSERT ON chunk_results
    FOR EACH ROW EXECUTE FUNCTION hne_history_chunk();
CREATE OR REPLACE TRIGGER hne_history_advance AFTER UPDATE OF state ON runs FOR EACH ROW
    WHEN ((OLD.state::json->>'generation') IS DISTINCT FROM (NEW.state::json->>'generation')
          OR (OLD.state::json->>'phase') IS DISTINCT FROM (NEW.state::json->>'phase'))
    EXECUTE FUNCTION hne_history_advance();
CREATE OR REPLACE TRIGGER hne_history_generation AFTER INSERT ON generations
    FOR EACH ROW EXECUTE FUNCTION hne_history_generation();
"""


@dataclass(frozen=True)
class Event:
    id: int
    kind: str
    generation: int | None
    phase: str | None
    chunk: int | None
    worker: str | None


def install(url: str) -> None:
    """The history's table and triggers, on a database whose tables exist (``url``: libpq's)."""
    with psycopg.connect(url, autocommit=True) as connection:
        connection.execute(INSTALL)


def read(url: str, run_id: int) -> list[Event]:
    with psycopg.connect(url) as connection:
        rows = connection.execute(
            "SELECT id, kind, generation, phase, chunk, worker FROM hne_history "
            "WHERE run_id = %s ORDER BY id", (run_id,)).fetchall()
    return [Event(*row) for row in rows]


def last_id(url: str) -> int:
    with psycopg.connect(url, connect_timeout=5) as connection:
        return connection.execute("SELECT coalesce(max(id), 0) FROM hne_history").fetchone()[0]


def accepted_since(url: str, after: int, kind: str, worker_prefix: str = "") -> bool:
    """Whether a write of ``kind`` (from a worker named ``worker_prefix``...) was accepted
    after history row ``after``."""
    with psycopg.connect(url, connect_timeout=5) as connection:
        return connection.execute(
            "SELECT EXISTS (SELECT 1 FROM hne_history WHERE id > %s AND kind = %s AND "
            "coalesce(worker, '') LIKE %s)", (after, kind, worker_prefix + "%")).fetchone()[0]


@dataclass
class Check:
    """A run's history read against exactly-once results: each list names what it found."""

    duplicated: list[str] = field(default_factory=list)  # a chunk accepted twice
    late: list[str] = field(default_factory=list)  # a chunk accepted after its phase ended
    lost: list[str] = field(default_factory=list)  # a phase left without one of its chunks
    order: list[str] = field(default_factory=list)  # phases or generations repeated, reordered

    @property
    def violations(self) -> list[str]:
        return self.duplicated + self.late + self.lost + self.order


def check(events: list[Event]) -> Check:
    """Everything in a run's history that exactly-once results forbid.

    A phase's chunks are numbered from 0, and every evaluate (validate) phase of a run has as
    many as any other: a phase left with fewer than the most any phase of its kind had lost
    one (its gather could not have told the algorithm, so a lost chunk would also show as a
    stalled run)."""
    found = Check()
    chunks = Counter((e.generation, e.phase, e.chunk) for e in events if e.kind == "chunk")
    found.duplicated = [f"chunk {key} accepted {n} times" for key, n in sorted(chunks.items())
                        if n > 1]
    advances = [e for e in events if e.kind == "advance"]
    ended: dict[tuple[int | None, str | None], int] = {}  # phase -> the advance that left it
    for before, after in itertools.pairwise(advances):
        ended.setdefault((before.generation, before.phase), after.id)
    found.late = [f"chunk {(e.generation, e.phase, e.chunk)} accepted (from {e.worker}) after "
                  "its phase ended" for e in events if e.kind == "chunk"
                  and e.id > ended.get((e.generation, e.phase), e.id)]
    held: dict[tuple[int | None, str | None], set[int | None]] = {key: set() for key in ended}
    for generation, phase, chunk in chunks:
        held.setdefault((generation, phase), set()).add(chunk)
    most = Counter()
    for (_, phase), indices in held.items():
        most[phase] = max(most[phase], len(indices))
    found.lost = [f"phase {key} left with chunks {sorted(held[key])} of {most[key[1]]}"
                  for key in ended if held[key] != set(range(most[key[1]]))
                  and key[1] in ("evaluate", "validate")]
    seen = [(e.generation, e.phase) for e in advances]
    found.order = [f"phase {key} entered {n} times" for key, n in Counter(seen).items() if n > 1]
    rank = [(g, {"evaluate": 0, "validate": 1}.get(p, 2)) for g, p in seen if g is not None]
    if rank != sorted(rank):
        found.order.append(f"phases entered out of order: {seen}")
    generations = [e.generation for e in events if e.kind == "generation"]
    if generations != list(range(len(generations))):
        found.order.append(f"generations stored as {generations}, not 0, 1, 2, ... once each")
    return found
