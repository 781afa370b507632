"""A replay, done: decode the elite, run its episodes, render the first one to a GIF.

Run by the ``worker.tasks.replay`` job on a worker, or, on a server with no queue configured,
in the API's thread pool. Either way the outcome (or the error) is stored on the replay row,
where the API reads it back.
"""

from __future__ import annotations

import logging

from sqlalchemy.orm import Session, sessionmaker

from backend import crud
from backend.status import ReplayStatus

log = logging.getLogger("hne.replay")


def execute_replay(sessions: sessionmaker[Session], replay_id: int, render: bool = True,
                   player: str | None = None) -> str:
    """Play the replay and store its outcome; ``player``: the worker incarnation playing it,
    written on its row so that the reconciler plays it again should this worker die (or the
    API process playing it itself, judged by the next API on its host: backend.api_player)."""
    from worker.evolution.elite_file import EliteDocument
    from worker.evolution.evaluation import Evaluator
    from worker.evolution.recording import record_episode
    from worker.numerics import check_process
    from worker.video import encode_gif

    with sessions() as session:
        replay = crud.start_replay(session, replay_id, player)
        if replay is None:
            return f"skipped: replay {replay_id} is not queued"
        stored, seeds = replay.document, list(replay.seeds)
        render = render and replay.render  # a test of an elite plays for its returns only
    evaluator = None
    try:  # from here every error is the replay's outcome, stored where the client reads it
        document = EliteDocument.model_validate(stored)
        check_process(document.config.numerics)
        evaluator = Evaluator(document.config, cache_bytes=0,
                              checkpoints=document.checkpoint_store())
        genome = document.genome_object()
        result = evaluator.evaluate([genome], [seeds],
                                    observation_norm=document.observation_norm)
        video = video_frames = None
        if render:
            try:
                recording = record_episode(evaluator, genome, seeds[0],
                                           observation_norm=document.observation_norm)
                video, video_frames = encode_gif(recording.frames), len(recording.frames)
            except Exception as exc:  # returns are the result; a preview is a bonus
                log.warning("replay %s: no video (%s: %s)", replay_id, type(exc).__name__, exc)
    except Exception as exc:  # stored on the replay, where the client reads it
        with sessions() as session:
            stored_now = crud.finish_replay(session, replay_id, player=player,
                                            error=f"{type(exc).__name__}: {exc}")
        return ReplayStatus.FAILED if stored_now else _superseded(replay_id)
    finally:
        if evaluator is not None:
            evaluator.close()
    with sessions() as session:
        stored_now = crud.finish_replay(session, replay_id, player=player,
                                        returns=result.returns[0], frames=result.frames,
                                        video=video, video_frames=video_frames)
    return ReplayStatus.COMPLETED if stored_now else _superseded(replay_id)


def _superseded(replay_id: int) -> str:
    return f"superseded: replay {replay_id} was played again meanwhile (this worker was late)"
