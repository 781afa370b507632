"""The queue's bookkeeping: a run's state, its stored chunks, the atomic step past a phase,
pause and resume, and what active runs have done lately."""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, defer

from worker.evolution.observation_norm import ObservationStats
from worker.evolution.reports import GenerationReport, TestReport

from ..exceptions import NotFoundError
from ..models import ChunkResult, Generation, Run, utcnow
from ..status import RunStatus
from .checkpoints import has_checkpoints, prune_checkpoints
from .results import add_generation, add_test
from .runs import get_run, run_phase, set_status, transition


def init_state(session: Session, run_id: int, state: dict[str, Any],
               initial_policies: dict[str, Any] | None = None) -> Run:
    """Give a run its initial algorithm state (and generation 0's probe), unless it has one
    already."""
    run = session.scalar(select(Run).where(Run.id == run_id).with_for_update())
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    if run.state is None:
        run.state = state
        run.initial_policies = initial_policies
    if run.status == RunStatus.QUEUED:
        transition(run, RunStatus.RUNNING)
    session.commit()
    return run


class ChunkStored(StrEnum):
    """What became of a chunk's results offered to the database."""

    STORED = "stored"
    DUPLICATE = "duplicate"  # stored already (the chunk was played twice): dropped
    STALE = "stale"  # its run is past that phase: refused


def store_chunk(session: Session, run_id: int, generation: int, phase: str, chunk: int, *,
                returns: list[list[float]], lengths: list[list[int]], frames: int, steps: int,
                wall_s: float, decode_s: float, worker: str,
                observation_stats: ObservationStats | None = None) -> ChunkStored:
    """Keep one chunk's results, once, and only while its run is in that phase.

    The run's (generation, phase) is the fencing token (Kleppmann, "How to do distributed
    locking", 2016): a worker paused or cut off past its heartbeat, whose chunk was played
    again elsewhere, can wake after the run has moved on. Its result is refused: stored into a
    phase that is over, it would be that chunk's second acceptance, and no gather reads it.

    The insert comes first, then the check, in one transaction. On SQLite the insert takes
    the write lock, so the check reads the latest commit. On Postgres the insert's foreign key
    waits for an ``advance_run`` holding the run's row, and the check's lock holds that row
    until this commit: an advance either comes before the check (the chunk is refused) or
    after the commit (and drops the chunk with its phase). The lock is FOR NO KEY UPDATE, the
    one this commit's change number takes anyway (backend/changes.py): two chunks that each
    held FOR SHARE and then asked for it would deadlock.
    """
    session.add(ChunkResult(run_id=run_id, generation=generation, phase=phase, chunk=chunk,
                            returns=returns, lengths=lengths, frames=frames, steps=steps,
                            wall_s=wall_s, decode_s=decode_s, worker=worker,
                            observation_stats=observation_stats and observation_stats.model_dump()))
    try:
        session.flush()
    except IntegrityError:
        session.rollback()
        return ChunkStored.DUPLICATE
    at = session.execute(select(Run.state_generation, Run.state_phase).where(Run.id == run_id)
                         .with_for_update(key_share=True)).one_or_none()
    if at is None or tuple(at) != (generation, phase):
        session.rollback()
        return ChunkStored.STALE
    return ChunkStored.STORED if _commit_unless_duplicate(session) else ChunkStored.DUPLICATE


def chunk_observation_stats(chunk: ChunkResult) -> ObservationStats | None:
    """The observation sums a stored chunk sampled, if it sampled any."""
    stored = chunk.observation_stats
    return None if stored is None else ObservationStats.model_validate(stored)


def _commit_unless_duplicate(session: Session) -> bool:
    """Commit; False (and nothing written) when a unique key says it was done already."""
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        return False
    return True


def stored_chunks(session: Session, run_id: int, generation: int, phase: str
                  ) -> dict[int, ChunkResult]:
    rows = session.scalars(select(ChunkResult).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase))
    return {row.chunk: row for row in rows}


def stored_chunk_numbers(session: Session, run_id: int, generation: int, phase: str
                         ) -> set[int]:
    """Which of the phase's chunks are stored: their numbers only, not their results (the
    reconciler asks every few seconds, of phases of up to thousands of chunks)."""
    return set(session.scalars(select(ChunkResult.chunk).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase)))


def stored_chunk_count(session: Session, run_id: int, generation: int, phase: str) -> int:
    """How many of the phase's chunks are stored (asked after each store: is it the last?)."""
    return int(session.scalar(select(func.count()).select_from(ChunkResult).where(
        ChunkResult.run_id == run_id, ChunkResult.generation == generation,
        ChunkResult.phase == phase)) or 0)


def advance_run(session: Session, run_id: int, generation: int, phase: str,
                new_state: dict[str, Any], report: GenerationReport | TestReport | None,
                numerics: dict[str, str] | None = None) -> bool:
    """Move a run past one phase, atomically: new state, its report, its chunks dropped.

    False when the run is no longer in that phase (another gather got there first): the
    caller's duplicate work is dropped, never counted twice. The stored state is read only
    where the run has vectors to prune: a GA's is every genome's seed list (worker/phases.py).
    """
    run = session.scalar(select(Run).options(defer(Run.state)).where(
        Run.id == run_id).with_for_update())
    if run is None:
        raise NotFoundError(f"run {run_id} does not exist", field="run_id")
    if tuple(run_phase(session, run_id)[2:]) != (generation, phase):
        session.rollback()
        return False
    try:
        state = run.state if has_checkpoints(session, run_id) else None
        run.state = new_state
        prune_checkpoints(session, run_id, [state, new_state],
                          report.elite if isinstance(report, GenerationReport) else None)
        if isinstance(report, GenerationReport):
            add_generation(session, run, report, numerics)
        elif isinstance(report, TestReport):
            add_test(run, report)
        session.execute(delete(ChunkResult).where(
            ChunkResult.run_id == run_id, ChunkResult.generation == generation,
            ChunkResult.phase == phase))
        if new_state.get("phase") == "done" and run.status == RunStatus.RUNNING:
            transition(run, RunStatus.COMPLETED)
        elif (run.pause_requested and run.status == RunStatus.RUNNING
              and new_state.get("phase") == "evaluate"):  # pause between generations
            transition(run, RunStatus.PAUSED)
            run.pause_requested = False
        session.commit()
    except IntegrityError:  # a duplicate that read the phase before the first one committed
        session.rollback()  # (SQLite has no FOR UPDATE), if the run moved on; else a real error
        if tuple(run_phase(session, run_id)[2:]) != (generation, phase):
            return False
        raise
    return True


def request_pause(session: Session, run_id: int) -> Run:
    """Queued runs pause at once; running ones after the phase in progress."""
    run = get_run(session, run_id)
    if run.status == RunStatus.RUNNING and run.state is not None:
        run.pause_requested = True
        session.commit()
        return run
    return set_status(session, run_id, RunStatus.PAUSED)


def resume(session: Session, run_id: int) -> Run:
    run = set_status(session, run_id, RunStatus.QUEUED)
    run.pause_requested = False
    session.commit()
    return run


def active_runs(session: Session) -> Sequence[tuple[int, bool, str | None]]:
    """Runs that should have work in the queue: (id, started, numerics), their states
    unread (the reconciler asks every few seconds)."""
    return [(id_, generation is not None, numerics) for id_, generation, numerics in
            session.execute(select(Run.id, Run.state_generation,
                                   Run.config["numerics"].as_string()).where(Run.status.in_(
                [RunStatus.QUEUED, RunStatus.RUNNING])).order_by(Run.id)).all()]


def active_progress(session: Session) -> list[dict[str, Any]]:
    """For each queued or running run: when it last stored anything (a chunk, a generation,
    a status), how long its slowest stored phase took (None before any is measured) and its
    numerics (which queue's workers play it)."""
    runs = session.execute(select(Run.id, Run.status, Run.updated_at, Run.started_at,
                                  Run.config).where(
        Run.status.in_([RunStatus.QUEUED, RunStatus.RUNNING])).order_by(Run.id)).all()
    if not runs:
        return []
    ids = [r.id for r in runs]
    chunks = {row[0]: (row[1], row[2]) for row in session.execute(
        select(ChunkResult.run_id, func.max(ChunkResult.created_at), func.max(ChunkResult.wall_s))
        .where(ChunkResult.run_id.in_(ids)).group_by(ChunkResult.run_id))}
    latest = select(Generation.run_id, func.max(Generation.index).label("index")).where(
        Generation.run_id.in_(ids)).group_by(Generation.run_id).subquery()
    phases = {row[0]: max(row[1], row[2]) for row in session.execute(
        select(Generation.run_id, Generation.evaluation_wall_s, Generation.validation_wall_s)
        .join(latest, (Generation.run_id == latest.c.run_id)
              & (Generation.index == latest.c.index)))}
    rows = []
    for run in runs:
        chunk_at, chunk_s = chunks.get(run.id, (None, None))
        stamps = [t for t in (run.updated_at, run.started_at, chunk_at) if t is not None]
        slowest = max([s for s in (phases.get(run.id), chunk_s) if s is not None], default=None)
        rows.append({"run_id": run.id, "status": run.status,
                     "last_progress_at": max(stamps), "slowest_phase_s": slowest,
                     "numerics": (run.config or {}).get("numerics")})
    return rows


def phase_progress(session: Session, run_id: int, playing: list[dict[str, Any]]
                   ) -> dict[str, Any]:
    """How far the run's current phase (its state's) is: its stored chunks, plus ``playing``,
    what the workers playing its other chunks last said (``backend.queue.chunks_playing``)."""
    run = get_run(session, run_id)
    state = run.state or {}
    generation, phase = state.get("generation"), state.get("phase")
    if run.status not in (RunStatus.QUEUED, RunStatus.RUNNING) or phase in (None, "done"):
        return {"generation": None, "phase": None, "chunks": None, "chunks_stored": 0,
                "episodes": None, "episodes_done": 0, "frames": 0, "frames_per_s": 0.0,
                "playing": [], "phase_eta_s": None, "run_eta_s": None}
    stored = stored_chunks(session, run_id, generation, phase)
    now = sorted((entry for entry in playing
                  if (entry["generation"], entry["phase"]) == (generation, phase)
                  and entry["chunk"] not in stored), key=lambda entry: entry["chunk"])
    chunks = [{**{key: entry[key] for key in ("chunk", "worker", "episodes_done", "episodes",
                                              "frames")},
               "frames_per_s": entry["frames"] / entry["wall_s"] if entry["wall_s"] else 0.0}
              for entry in now]
    found = {
        "generation": generation, "phase": phase,
        "chunks": now[0]["chunks"] if now else None, "chunks_stored": len(stored),
        "episodes": now[0]["phase_episodes"] if now else None,
        "episodes_done": sum(len(r) for row in stored.values() for r in row.returns)
        + sum(c["episodes_done"] for c in chunks),
        "frames": sum(row.frames for row in stored.values()) + sum(c["frames"] for c in chunks),
        "frames_per_s": sum(c["frames_per_s"] for c in chunks),
        "playing": chunks,
    }
    found["phase_eta_s"] = _phase_eta(found)
    found["run_eta_s"] = _run_eta(session, run, found, found["phase_eta_s"])
    return found


ETA_GENERATIONS = 6  # the latest generations whose pace times the rest of a run


def _phase_eta(p: dict[str, Any]) -> float | None:
    """Seconds left in the phase: its episodes still to play, at the frames per finished
    episode seen so far, at the playing chunks' frames/s; None before an episode ends."""
    if not p["episodes"] or not p["episodes_done"] or p["frames_per_s"] <= 0:
        return None
    left = max(0, p["episodes"] - p["episodes_done"])
    return left * (p["frames"] / p["episodes_done"]) / p["frames_per_s"]


def _run_eta(session: Session, run: Run, p: dict[str, Any], phase_eta: float | None
             ) -> float | None:
    """Seconds until the run's training budget ends (max_generations, or max_frames first;
    the final test is not counted): at the pace of its latest generations, or while it has
    fewer than two, at the phase's own pace as if each generation were this one. Only a
    display: nothing depends on the clocks it reads."""
    config = run.config or {}
    generations_left = max(0, int(config.get("max_generations", 0)) - run.generations_done)
    max_frames = config.get("max_frames")
    frames_left = None if max_frames is None else max(0, int(max_frames) - run.frames_total)
    recent = session.execute(select(Generation.created_at, Generation.frames_total)
                             .where(Generation.run_id == run.id)
                             .order_by(Generation.index.desc()).limit(ETA_GENERATIONS)).all()
    if len(recent) >= 2:
        seconds = (recent[0][0] - recent[-1][0]).total_seconds()
        frames = recent[0][1] - recent[-1][1]
        if seconds <= 0 or frames <= 0:
            return None
        per_generation, per_frame = seconds / (len(recent) - 1), seconds / frames
        since = max(0.0, (utcnow() - recent[0][0]).total_seconds())
    else:
        if phase_eta is None or p["phase"] != "evaluate":
            return None
        phase_frames = p["frames"] * p["episodes"] / p["episodes_done"]
        per_frame = 1.0 / p["frames_per_s"]
        per_generation, since = phase_frames * per_frame, phase_frames * per_frame - phase_eta
    left = [generations_left * per_generation]
    if frames_left is not None:
        left.append(frames_left * per_frame)
    return max(phase_eta or 0.0, min(left) - since)
