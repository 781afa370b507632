"""A webhook for scripts: when a run ends (completed, failed or cancelled), one POST of JSON to
``HNE_WEBHOOK_URL`` (Slack-style incoming hooks, a CI trigger, a notebook's listener).

Sent by the process that ended the run, after its commit: the worker whose gather stored the
last phase (completed), the worker whose job failed it (failed), the API that cancelled it.
The transition commits once (``crud.advance_run`` and ``set_status`` refuse a second), so a
run's end is announced at most once; a hook that is down misses it (one attempt, a short
timeout, a warning in the log): the database stays the source of truth, and scripts that must
not miss an end poll ``GET /runs?status=...``. The API's run page offers a browser
notification for the same moment."""

from __future__ import annotations

import logging
from typing import Any

from .settings import API_PREFIX, Settings

log = logging.getLogger(__name__)

WEBHOOK_TIMEOUT_S = 5.0
EVENT = "run.ended"
FIELDS = ("id", "name", "status", "env_id", "algorithm", "encoding", "seed", "group_name",
          "tags", "generations_done", "frames_total", "best_score", "last_score",
          "test_score", "error")


def payload(run: Any) -> dict[str, Any]:
    """What the hook receives: the event, the run's main fields and its API path."""
    body = {name: getattr(run, name) for name in FIELDS}
    body["group"] = body.pop("group_name")
    if body["error"]:
        body["error"] = body["error"][-2000:]  # the traceback's end: where it failed
    return {"event": EVENT, "status": run.status, "run": body,
            "path": f"{API_PREFIX}/runs/{run.id}"}


def announce_end(settings: Settings, run: Any) -> bool:
    """POST the run's end to the configured hook; False when none is set or it failed."""
    if not settings.webhook_url:
        return False
    import httpx

    try:
        response = httpx.post(settings.webhook_url, json=payload(run), timeout=WEBHOOK_TIMEOUT_S)
        response.raise_for_status()
    except httpx.HTTPError as exc:
        log.warning("the webhook %s did not take the end of run %s: %s", settings.webhook_url,
                    run.id, exc)
        return False
    return True
