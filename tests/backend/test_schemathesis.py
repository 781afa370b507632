"""Property-based requests generated from the app's own OpenAPI schema: none may be a 5xx.

The database is a SQLite file holding a few runs with real results, so that generated ids and
queries reach real rows too. The SSE streams are left out (a stream of a live run never ends);
tests/backend/test_results_api.py covers them.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import schemathesis
from hypothesis import HealthCheck, settings

from backend.main import create_app
from backend.migrate import upgrade
from backend.settings import Settings
from tests.backend.factories import evolve_into, tiny_config

EXAMPLES_PER_OPERATION = 25

_directory = Path(tempfile.mkdtemp(prefix="hne-schemathesis-"))
_url = f"sqlite:///{_directory / 'hne.db'}"
upgrade(_url)
app = create_app(Settings(database_url=_url, migrate_on_start=False))


def _seed_database() -> None:
    from backend import crud
    from backend.schemas import RunCreate

    with app.state.sessions() as session:
        for seed in (1, 2):
            (run,) = crud.create_runs(session, RunCreate(config=tiny_config(seed=seed),
                                                         group="seeded"), app.state.settings)
            evolve_into(app.state.sessions, run.id)
        crud.create_runs(session, RunCreate(name="queued"), app.state.settings)


_seed_database()
schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(path_regex="events")


@schema.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None,
          suppress_health_check=list(HealthCheck))
def test_no_generated_request_gets_a_server_error(case):
    response = case.call()
    assert response.status_code < 500, (case.method, case.formatted_path, response.text[:500])
