"""A worker host installed from another version of the project refuses to work.

The head records its engine identity at every start (``hne serve``, backend/crud/deployment.py;
worker/evolution/identity.py says what it holds). Before its first job a worker compares its
own with it: on a difference it would play the same genomes to other numbers and store them
beside the head's workers' results, so it fails that job (an infrastructure failure: the job
runs again on another worker, the run lives), stops, and says why.
"""

from __future__ import annotations

import logging
import os
import signal

from backend import crud
from worker.context import WorkerContext
from worker.evolution.exceptions import EngineMismatchError
from worker.evolution.identity import engine_identity, identity_differences

log = logging.getLogger("hne.worker")
# Read when the worker loads (``hne worker`` imports this with worker.tasks): the code this
# process runs, even if the files on disk are edited later.
LOADED = engine_identity()


def check_engine(ctx: WorkerContext) -> None:
    """Before this process's first job: is its engine the head's (crud.head_identity; none
    recorded, by a head from before revision 0017, means no check)? If not, it refuses every
    job and stops, saying why: a job it refuses runs again on another worker."""
    if ctx.engine_checked:
        return
    if ctx.refused is None:
        with ctx.sessions() as session:
            head = crud.head_identity(session)
        differences = {} if head is None else identity_differences(head, LOADED)
        if not differences:
            ctx.engine_checked = True
            return
        ctx.refused = (
            f"this worker's engine differs from the head's, so its results would "
            f"differ from the head's workers'; it takes no job and stops. Install the head's "
            f"version on this host. Differences (head, this worker): {differences}")
        log.error("%s", ctx.refused)
        ctx.stopping.set()
        os.kill(os.getpid(), signal.SIGTERM)  # RQ's warm stop, once this job has failed
    raise EngineMismatchError(ctx.refused)
