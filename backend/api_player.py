"""The API process as a replay's player, for the replays it plays itself (no queue, or Redis
unreachable when the replay was asked for), so that one it was playing when it died is played
again instead of staying running for ever.

A worker that dies mid-replay is found by its heartbeat in Redis (worker.reconciling); an API
without a queue has none. Its name says which process it was instead,
``api:<host>:<boot>:<pid namespace>:<pid>:<start time>``, and the next API to start on that
machine judges it: gone when no process has that pid, or when the process that has it started
at another time (the pid was reused). Only a name of this very machine and pid namespace
(hostname, kernel boot id, the namespace's inode) is judged, so that a process this one cannot
see (another machine or container of the same hostname, the previous boot) is never taken for
dead: a live player never loses its replay to this rescue, and a replay of another machine's
dead API waits for an API to start there. The replays found orphaned are queued again
(``crud.rescue_replay``: conditional on the player, at most ``MAX_REPLAY_RESCUES`` times) and
enqueued, or played by this API, one after another on a thread of its own, when it has no queue
either; so are replays left queued without a queue (an API killed before it began one).
"""

from __future__ import annotations

import logging
import os
import socket
import threading
from pathlib import Path

from fastapi import BackgroundTasks
from sqlalchemy.orm import Session, sessionmaker

from . import crud
from .models import Replay
from .queue import LOCAL_REPLAY_TASK, MAX_REPLAY_RESCUES, enqueue_replay, run_in_process
from .settings import Settings
from .status import ReplayStatus

PREFIX = "api:"
QUEUED_GRACE_S = 5.0  # a replay queued this long without a queue has no one to play it

log = logging.getLogger(__name__)


def _machine() -> str | None:
    """This kernel's boot and this process's pid namespace, or None where /proc says neither."""
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        return f"{boot}:{os.stat('/proc/self/ns/pid').st_ino}"
    except OSError:
        return None


def _started(pid: int) -> str | None:
    """When process ``pid`` started (clock ticks since boot, /proc/<pid>/stat's 22nd field),
    or None when there is no such process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]  # the fields after the command's name


def name(pid: int | None = None) -> str:
    """This API process as a replay's player (or process ``pid`` of this machine, as it would
    name itself)."""
    pid = os.getpid() if pid is None else pid
    return f"{PREFIX}{socket.gethostname()}:{_machine()}:{pid}:{_started(pid)}"


def is_api(player: str) -> bool:
    return player.startswith(PREFIX)


def known_dead(player: str) -> bool:
    """Whether the API process named ``player`` is known to be gone, judged from here."""
    machine = _machine()
    try:
        where, pid, started = player.removeprefix(PREFIX).rsplit(":", 2)
        pid = int(pid)
    except ValueError:
        return False
    if not is_api(player) or machine is None or where != f"{socket.gethostname()}:{machine}":
        return False
    return _started(pid) != started


def hand_out(settings: Settings, sessions: sessionmaker[Session], background: BackgroundTasks,
             replay: Replay) -> None:
    """A replay just stored, to a worker by the queue, or, on a server without one (or with
    Redis unreachable), to this process's thread pool after the response is sent."""
    if not enqueue_replay(settings, replay.id, replay.document["config"].get("numerics")):
        background.add_task(play, sessions, replay.id)


def play(sessions: sessionmaker[Session], replay_id: int) -> None:
    """Play a replay in this process (the route's background task, or a rescue's thread)."""
    run_in_process(LOCAL_REPLAY_TASK, sessions, replay_id, True, name())


def rescue_dead_apis(sessions: sessionmaker[Session], settings: Settings) -> list[str]:
    """Queue again the running replays of this machine's dead API processes, and have each one
    played, with any replay left queued without a queue. Called as the API starts: a rescue is
    best effort, and an error in it is logged, never a reason not to start."""
    try:
        return _rescue(sessions, settings)
    except Exception as exc:
        log.warning("replays of dead API processes not rescued: %s: %s", type(exc).__name__, exc)
        return []


def _rescue(sessions: sessionmaker[Session], settings: Settings) -> list[str]:
    with sessions() as session:
        orphans = [(replay_id, player, numerics) for replay_id, player, numerics
                   in crud.played_replays(session) if is_api(player) and known_dead(player)]
    actions, unqueued = [], []
    for replay_id, player, numerics in orphans:
        reason = f"its API process {player} died while it played it"
        with sessions() as session:
            outcome = crud.rescue_replay(session, replay_id, player, MAX_REPLAY_RESCUES, reason)
        if outcome == ReplayStatus.QUEUED:
            if not enqueue_replay(settings, replay_id, numerics):
                unqueued.append(replay_id)
            actions.append(f"replay {replay_id}: {reason}; played again")
        elif outcome == ReplayStatus.FAILED:
            actions.append(f"replay {replay_id}: {reason}; failed, rescued too often")
    if not settings.redis_url:  # nothing else will ever play a queued replay
        with sessions() as session:
            waiting = [i for i, _ in crud.queued_replays(session, older_than_s=QUEUED_GRACE_S)]
        unqueued += [i for i in waiting if i not in unqueued]
    if unqueued:  # each start is conditional: one another API began meanwhile is skipped
        threading.Thread(target=lambda: [play(sessions, i) for i in unqueued], daemon=True,
                         name="rescued-replays").start()
    for action in actions:
        log.warning(action)
    return actions
