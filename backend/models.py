"""The database tables (SQLAlchemy 2, typed). Alembic's migrations in migrations/ create them.

Longer than most modules because it is the whole schema in one place: every table, with the
comment that says what each column keeps, is read here and checked against the migrations
(tests/backend/test_migrations.py) as one."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
    false,
    true,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship, validates
from sqlalchemy.types import TypeDecorator

from .status import ReplayStatus


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator):
    """A timestamp that is always read back as UTC, with its offset, from every database.

    SQLite has no time zones: it gives back a naive datetime, which the API would send
    without an offset and a browser would then read as *local* time. Values are stored in
    UTC and read back aware, so SQLite and Postgres answer the same RFC 3339 string."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is not None and value.tzinfo is not None:
            value = value.astimezone(UTC)
        return value

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict] = {dict[str, Any]: JSON, list[Any]: JSON}


class Run(Base):
    __tablename__ = "runs"
    # A run's id never names another run, even after it is deleted: SQLite would otherwise
    # hand the largest id out again (migration 0012); Postgres's sequence never does. A later
    # migration that rebuilds this table on SQLite (a batch) must pass
    # table_kwargs={"sqlite_autoincrement": True}: a rebuild from reflection drops it.
    __table_args__: ClassVar[dict] = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    status: Mapped[str] = mapped_column(String(16), index=True)
    algorithm: Mapped[str] = mapped_column(String(16), index=True)
    encoding: Mapped[str] = mapped_column(String(16), index=True)
    env_id: Mapped[str] = mapped_column(String(64), index=True)
    config: Mapped[dict[str, Any]]
    seed: Mapped[int] = mapped_column(BigInteger)
    group_name: Mapped[str | None] = mapped_column(String(200), index=True)
    tags: Mapped[list[Any]]
    notes: Mapped[str] = mapped_column(Text, default="")
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow,
                                                 onupdate=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    generations_done: Mapped[int] = mapped_column(Integer, default=0)
    frames_total: Mapped[int] = mapped_column(BigInteger, default=0)
    best_score: Mapped[float | None] = mapped_column(Float)
    last_score: Mapped[float | None] = mapped_column(Float)
    test_score: Mapped[float | None] = mapped_column(Float)
    # Every return of the final test (in test-seed order) and the frames it played; null for
    # runs tested before these columns existed (they kept only the mean, test_score).
    test_returns: Mapped[list[Any] | None] = mapped_column(JSON)
    frames_test: Mapped[int | None] = mapped_column(BigInteger)
    genome_size: Mapped[int] = mapped_column(Integer)
    policy_params: Mapped[int] = mapped_column(Integer)
    # The algorithm's state at the last finished phase, as JSON (worker.evolution.registry):
    # what a worker resumes from, whatever happened to Redis or the other workers.
    state: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # The state's generation and phase, kept beside it (set whenever ``state`` is): the queue
    # asks where a run stands for every chunk, and reading them out of a 10,000-genome
    # state's JSON cost the database 8 ms a time (migration 0018).
    state_generation: Mapped[int | None] = mapped_column(Integer)
    state_phase: Mapped[str | None] = mapped_column(String(16))
    pause_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    # What generation 0's policies do with their inputs (worker.evolution.reports
    # .InitialPolicies as JSON), probed when the run starts; null for runs started before.
    initial_policies: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    # The change sequence's value at this run's last stored change (backend/changes.py): what
    # the live streams follow and a reconnecting client resumes from (Last-Event-ID).
    change_seq: Mapped[int] = mapped_column(BigInteger, server_default="0", index=True)
    # The run a clone repeats (the same config and seed): the same sample, not another one.
    repeat_of: Mapped[int | None] = mapped_column(
        ForeignKey("runs.id", ondelete="SET NULL", name="fk_runs_repeat_of"))
    # Out of the runs list's way (it shows archived runs only when asked), never deleted.
    archived: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false(),
                                           index=True)

    # The sweep that made this run and the index of its point there (null: made by hand).
    sweep_id: Mapped[int | None] = mapped_column(
        ForeignKey("sweeps.id", ondelete="SET NULL", name="fk_runs_sweep_id"), index=True)
    sweep_point: Mapped[int | None] = mapped_column(Integer)

    generations: Mapped[list[Generation]] = relationship(
        back_populates="run", cascade="all, delete-orphan", passive_deletes=True)

    @validates("state")
    def _position(self, _key: str, state: dict[str, Any] | None) -> dict[str, Any] | None:
        self.state_generation = None if state is None else state.get("generation")
        self.state_phase = None if state is None else state.get("phase")
        return state


class Sweep(Base):
    """Runs made as one object: a base config, swept fields and their points, seeds per point.

    Its runs carry ``sweep_id`` and play at most ``parallel`` at a time (the rest wait, status
    ``waiting``), so a sweep shares the workers with other runs like a few runs, not like all
    of its own. ``spec`` is the request as given; ``points`` what it expanded to, once."""

    __tablename__ = "sweeps"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    spec: Mapped[dict[str, Any]]
    # [{"index", "values": {dotted field: value}, "group"}], in the order the runs were made.
    points: Mapped[list[Any]]
    seeds: Mapped[int] = mapped_column(Integer)
    parallel: Mapped[int] = mapped_column(Integer)
    estimate: Mapped[dict[str, Any]]
    paused: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    cancelled_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    # Written first by every admission (crud.sweeps.admit_waiting): the write takes the row's
    # lock on Postgres and SQLite's write lock before the active runs are counted.
    admitted_at: Mapped[datetime | None] = mapped_column(UTCDateTime())


class Generation(Base):
    __tablename__ = "generations"
    __table_args__ = (UniqueConstraint("run_id", "index", name="uq_generation_run_index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    index: Mapped[int] = mapped_column(Integer)
    frames_total: Mapped[int] = mapped_column(BigInteger)
    frames_generation: Mapped[int] = mapped_column(BigInteger)
    frames_evaluation: Mapped[int] = mapped_column(BigInteger)
    frames_validation: Mapped[int] = mapped_column(BigInteger)
    fitness_max: Mapped[float] = mapped_column(Float)
    fitness_mean: Mapped[float] = mapped_column(Float)
    fitness_median: Mapped[float] = mapped_column(Float)
    fitness_std: Mapped[float] = mapped_column(Float)
    summary: Mapped[dict[str, Any]]
    # Every individual's fitness, float64 little-endian: 8 KB for N=1000 where JSON takes ~20.
    fitness: Mapped[bytes] = mapped_column(LargeBinary)
    elite_validation_mean: Mapped[float] = mapped_column(Float)
    elite_validation_std: Mapped[float] = mapped_column(Float)
    layer_scales: Mapped[dict[str, Any]]
    # What the algorithm says of its own update (OpenAI-ES: grad_norm, update_ratio,
    # mean_norm); None for the Deep GA, random search and every generation stored before ES.
    algorithm_stats: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    evaluation_wall_s: Mapped[float] = mapped_column(Float)
    validation_wall_s: Mapped[float] = mapped_column(Float)
    decode_wall_s: Mapped[float] = mapped_column(Float)
    # How the elite was chosen: {"elite_index", "candidates": [{"index", "training_fitness",
    # "validation_mean", "validation_std"}]} (the report's); null for generations stored
    # before it was kept (their lineage infers the elite's index: worker/evolution/lineage.py).
    selection: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)

    run: Mapped[Run] = relationship(back_populates="generations")


class Elite(Base):
    __tablename__ = "elites"
    __table_args__ = (UniqueConstraint("run_id", "generation", name="uq_elite_run_generation"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    generation: Mapped[int] = mapped_column(Integer)
    genome: Mapped[dict[str, Any]]
    validation_mean: Mapped[float] = mapped_column(Float)
    validation_std: Mapped[float] = mapped_column(Float)
    validation_seeds: Mapped[list[Any]]
    validation_returns: Mapped[list[Any]]
    numerics: Mapped[dict[str, Any]]
    # policy.observation_norm 'running': the normaliser the elite was validated with
    # (worker.evolution.observation_norm.ObservationNorm as JSON); null: raw observations.
    observation_norm: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class WeightStat(Base):
    __tablename__ = "weight_stats"
    __table_args__ = (UniqueConstraint("run_id", "generation", "kind", "name",
                                       name="uq_weight_stat"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    generation: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(16))  # policy | genome | direct_init
    name: Mapped[str] = mapped_column(String(64))
    stats: Mapped[dict[str, Any]]


class Replay(Base):
    """An elite decoded and run again on chosen episodes (uploaded, or one of a run's)."""

    __tablename__ = "replays"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"),
                                               index=True)
    status: Mapped[str] = mapped_column(String(16))
    document: Mapped[dict[str, Any]]  # the elite document (config + genome + recorded episodes)
    seeds: Mapped[list[Any]]
    returns: Mapped[list[Any] | None] = mapped_column(JSON)
    recorded_returns: Mapped[list[Any] | None] = mapped_column(JSON)
    frames: Mapped[int | None] = mapped_column(BigInteger)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    # The first episode rendered to an animated GIF by the worker (None: not rendered).
    video: Mapped[bytes | None] = mapped_column(LargeBinary, deferred=True)
    video_frames: Mapped[int | None] = mapped_column(Integer)
    # Who plays it, or played it: the worker incarnation (worker/runner.py) whose heartbeat
    # the reconciler watches, so that a killed worker's replay is played again (None: queued,
    # or played by the API itself or a worker without a heartbeat).
    player: Mapped[str | None] = mapped_column(String(200))
    # How many times the reconciler queued it again after its player died (it gives up after
    # a few: a replay that kills every worker that plays it must not go round for ever).
    rescues: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    # Whether the first episode is rendered to a GIF: a test of an elite (EliteTest) plays
    # its episodes for their returns only (rows written before this column was: rendered).
    render: Mapped[bool] = mapped_column(Boolean, default=True, server_default=true())


class EliteTest(Base):
    """A test of one generation's elite: ``episodes`` episodes on seeds that took no part in
    choosing it (worker/evolution/episode_seeds.py), played as a replay (so on the queue, and
    played again should its player die) and kept for ever, one per (run, generation, episodes).
    What a comparison scores a run by at its budget (backend/scoring.py)."""

    __tablename__ = "elite_tests"
    __table_args__ = (UniqueConstraint("run_id", "generation", "episodes",
                                       name="uq_elite_tests_run_generation_episodes"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    generation: Mapped[int] = mapped_column(Integer)
    episodes: Mapped[int] = mapped_column(Integer)
    replay_id: Mapped[int] = mapped_column(ForeignKey("replays.id", ondelete="CASCADE"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    replay: Mapped[Replay] = relationship(lazy="joined")

    @property
    def mean(self) -> float | None:
        """The mean return over its episodes, once its replay has completed."""
        returns = self.replay.returns if self.replay.status == ReplayStatus.COMPLETED else None
        return sum(returns) / len(returns) if returns else None


class Checkpoint(Base):
    """A dense vector of a run (an ES mean or Adam moment), named by the sha256 of its bytes
    (float32 little-endian, worker.evolution.checkpoints): what its genomes' ``base`` names."""

    __tablename__ = "checkpoints"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"),
                                        primary_key=True)
    digest: Mapped[str] = mapped_column(String(71), primary_key=True, index=True)
    size: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class ChunkResult(Base):
    """One evaluated chunk of a phase: stored once, so finished work survives losing Redis."""

    __tablename__ = "chunk_results"
    __table_args__ = (UniqueConstraint("run_id", "generation", "phase", "chunk",
                                       name="uq_chunk_result"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"), index=True)
    generation: Mapped[int] = mapped_column(Integer)
    phase: Mapped[str] = mapped_column(String(16))
    chunk: Mapped[int] = mapped_column(Integer)
    returns: Mapped[list[Any]]
    lengths: Mapped[list[Any]]
    frames: Mapped[int] = mapped_column(BigInteger)
    steps: Mapped[int] = mapped_column(BigInteger)
    wall_s: Mapped[float] = mapped_column(Float)
    decode_s: Mapped[float] = mapped_column(Float)
    worker: Mapped[str] = mapped_column(String(200))
    # policy.observation_norm 'running', training phases: the chunk's sampled observation
    # sums (worker.evolution.observation_norm.ObservationStats as JSON); null otherwise.
    observation_stats: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class Deployment(Base):
    """The head's engine identity (worker/evolution/identity.py), recorded by ``hne serve`` at
    every start: worker hosts compare their own with it and refuse to work on a mismatch."""

    __tablename__ = "deployment"

    name: Mapped[str] = mapped_column(String(32), primary_key=True)  # "head"
    identity: Mapped[dict[str, Any]] = mapped_column(JSON)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class ChangeCounter(Base):
    """One row: the change sequence's last value, bumped by every commit that changes a run
    (backend/changes.py). Its row lock orders the bumps as their commits are ordered."""

    __tablename__ = "change_counter"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    seq: Mapped[int] = mapped_column(BigInteger)


class RunDeletion(Base):
    """A deleted run's tombstone: a stream that reconnects learns what went while it was away."""

    __tablename__ = "run_deletions"

    seq: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=False)
    run_id: Mapped[int] = mapped_column(Integer)
