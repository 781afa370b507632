"""The API process as a replay's player, for the replays it plays itself (a server without a
queue), so that one it was playing when it died is played again instead of staying running.

A worker that dies mid-replay is found by its heartbeat in Redis (worker.reconciling); an API
without a queue has none. Its name says where it ran instead, ``api:<host>:<pid>:<token>``,
and the next API to start on that host judges it: gone when no process has that pid, or when
the pid is the judge's own (a new process took it: the token differs). A pid that is alive is
left alone, whether another API's or reused by an unrelated process; so is a name from another
host. So a live player never loses its replay to this rescue. The replays of a dead API are then
queued again (``crud.rescue_replay``: conditional on the player, at most
``MAX_REPLAY_RESCUES`` times) and enqueued, or played by this API when it has no queue either.
"""

from __future__ import annotations

import errno
import logging
import os
import secrets
import socket
import threading

from sqlalchemy.orm import Session, sessionmaker

from . import crud
from .queue import LOCAL_REPLAY_TASK, MAX_REPLAY_RESCUES, enqueue_replay, run_in_process
from .settings import Settings
from .status import ReplayStatus

PREFIX = "api:"
_TOKEN = secrets.token_hex(4)  # this process's, unlike its pid never taken by another

log = logging.getLogger(__name__)


def name() -> str:
    """This API process as a replay's player."""
    return f"{PREFIX}{socket.gethostname()}:{os.getpid()}:{_TOKEN}"


def is_api(player: str) -> bool:
    return player.startswith(PREFIX)


def known_dead(player: str) -> bool:
    """Whether the API process named ``player`` is known to be gone, judged from this host."""
    try:
        host, pid, token = player.removeprefix(PREFIX).rsplit(":", 2)
        pid = int(pid)
    except ValueError:
        return False
    if not is_api(player) or host != socket.gethostname():
        return False
    if pid == os.getpid():
        return token != _TOKEN
    try:
        os.kill(pid, 0)
    except OSError as exc:
        return exc.errno == errno.ESRCH  # EPERM: a process of another user has the pid
    return False


def play(sessions: sessionmaker[Session], replay_id: int) -> None:
    """Play a replay in this process, after the response (the route's background task)."""
    run_in_process(LOCAL_REPLAY_TASK, sessions, replay_id, True, name())


def rescue_dead_apis(sessions: sessionmaker[Session], settings: Settings) -> list[str]:
    """Queue again the running replays of this host's dead API processes, and have each one
    played: enqueued, or played here on a thread of its own. Called as the API starts."""
    with sessions() as session:
        orphans = [(replay_id, player, numerics) for replay_id, player, numerics
                   in crud.played_replays(session) if is_api(player) and known_dead(player)]
    actions = []
    for replay_id, player, numerics in orphans:
        reason = f"its API process {player} died while it played it"
        with sessions() as session:
            outcome = crud.rescue_replay(session, replay_id, player, MAX_REPLAY_RESCUES, reason)
        if outcome == ReplayStatus.QUEUED:
            if not enqueue_replay(settings, replay_id, numerics):
                threading.Thread(target=play, args=(sessions, replay_id), daemon=True,
                                 name=f"replay-{replay_id}").start()
            actions.append(f"replay {replay_id}: {reason}; played again")
        elif outcome == ReplayStatus.FAILED:
            actions.append(f"replay {replay_id}: {reason}; failed, rescued too often")
    for action in actions:
        log.warning(action)
    return actions
