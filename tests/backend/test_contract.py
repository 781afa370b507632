"""The API's contract, exactly: one error shape for every 4xx, UTC offsets from both
databases, security declared only where it is required, and no 5xx for any order of control
actions on runs in any state (with a real Redis holding their jobs)."""

from __future__ import annotations

import random

import pytest

from harness.processes import redis_server
from tests.backend.factories import make_client, tiny_config

CONTROL = {"cancel": 4, "pause": 4, "resume": 4, "clone": 2, "delete": 1, "get": 2}


def _uniform(response) -> bool:
    detail = response.json()["detail"]
    return isinstance(detail, list) and detail and all(
        set(d) == {"field", "message", "type"} and d["field"] and d["message"] for d in detail)


def test_timestamps_carry_a_utc_offset_on_every_database(database_url):
    with make_client(database_url) as client:
        created = client.post("/api/v1/runs", json={"config": tiny_config()}).json()
        listed = client.get("/api/v1/runs").json()["items"][0]
    for stamp in (created["created_at"], created["updated_at"], listed["created_at"]):
        assert stamp.endswith("Z") or stamp.endswith("+00:00"), stamp


@pytest.mark.parametrize("body, content_type", [
    (b"\xff\xfe not utf-8", "application/json"),
    (b"{nope", "application/json"),
    (b"a=1", "application/x-www-form-urlencoded"),
    (b"[1, 2]", "application/json"),
])
def test_a_body_that_does_not_parse_gets_the_one_error_shape(tmp_path, body, content_type):
    with make_client(f"sqlite:///{tmp_path / 'hne.db'}") as client:
        response = client.post("/api/v1/runs", content=body,
                               headers={"content-type": content_type})
    assert 400 <= response.status_code < 500 and _uniform(response), response.text


def test_a_wrong_method_lists_every_method_of_the_path(tmp_path):
    with make_client(f"sqlite:///{tmp_path / 'hne.db'}") as client:
        wrong = client.request("PUT", "/api/v1/runs")
        unknown = client.get("/api/v1/no-such-thing")
    assert wrong.status_code == 405 and _uniform(wrong)
    assert wrong.headers["allow"] == "GET, POST, HEAD"
    assert unknown.status_code == 404 and _uniform(unknown)


def _secured(schema: dict) -> dict[str, bool]:
    return {f"{method.upper()} {path}": bool(op.get("security"))
            for path, ops in schema["paths"].items() for method, op in ops.items()}


def test_openapi_declares_bearer_security_only_where_a_token_is_required(tmp_path):
    url = f"sqlite:///{tmp_path / 'hne.db'}"
    with make_client(url) as client:
        assert not any(_secured(client.get("/openapi.json").json()).values())
    with make_client(url, api_token="t") as client:
        schema = client.get("/openapi.json").json()
        assert client.get("/api/v1/runs").status_code == 200  # reads need no token
        assert client.post("/api/v1/runs", json={}).status_code == 401
    secured = _secured(schema)
    assert secured["POST /api/v1/runs"] and secured["POST /api/v1/runs/{run_id}/cancel"]
    assert not secured["GET /api/v1/runs"] and not secured["GET /api/v1/runs/{run_id}"]
    assert "401" in schema["paths"]["/api/v1/runs"]["post"]["responses"]
    assert "401" not in schema["paths"]["/api/v1/runs"]["get"]["responses"]
    assert schema["paths"]["/api/v1/runs/{run_id}"]["get"]["responses"]["404"]["content"][
        "application/json"]["schema"] == {"$ref": "#/components/schemas/ErrorPublic"}
    with make_client(url, api_token="t", read_token_required=True) as client:
        schema = client.get("/openapi.json").json()
        assert client.get("/api/v1/runs").status_code == 401
    assert _secured(schema)["GET /api/v1/runs"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_control_actions_in_any_order_never_answer_a_server_error(tmp_path, seed):
    rng = random.Random(seed)
    headers = {"Authorization": "Bearer t"}
    with redis_server(tmp_path) as redis_url, make_client(
            f"sqlite:///{tmp_path / 'hne.db'}", redis_url=redis_url, api_token="t") as client:
        ids = [client.post("/api/v1/runs", json={"config": tiny_config(seed=k)},
                           headers=headers).json()["id"] for k in range(3)]
        seen = set()
        for _ in range(120):
            run_id = rng.choice(ids)
            (action,) = rng.choices(list(CONTROL), weights=list(CONTROL.values()))
            if action == "delete":
                response = client.delete(f"/api/v1/runs/{run_id}", headers=headers)
            elif action == "get":
                response = client.get(f"/api/v1/runs/{run_id}")
            else:
                response = client.post(f"/api/v1/runs/{run_id}/{action}", headers=headers)
                if action == "clone" and response.status_code == 201:
                    ids.append(response.json()["id"])
            assert response.status_code < 500, (action, response.text)
            if response.status_code >= 400:
                assert _uniform(response), response.text
            seen.add((action, response.status_code))
    assert ("cancel", 200) in seen and ("cancel", 409) in seen  # both states were reached


def test_contracts_the_dashboard_learns_are_the_backends_own(tmp_path):
    from typing import get_args

    from backend.schemas import CURVE_FIELDS, RunSortKey
    from backend.status import FINISHED, TRANSITIONS, RunStatus

    with make_client(f"sqlite:///{tmp_path / 'hne.db'}") as client:
        body = client.get("/api/v1/contracts").json()
        run = client.post("/api/v1/runs", json={"config": tiny_config()}).json()
        row = client.get(f"/api/v1/runs/{run['id']}/generations",
                         params={"fields": ",".join(body["curve_fields"])})
    assert body["statuses"] == list(RunStatus) and set(body["finished"]) == FINISHED
    assert body["transitions"] == {s: sorted(TRANSITIONS[s], key=list(RunStatus).index)
                                   for s in RunStatus}
    assert body["sort_keys"] == list(get_args(RunSortKey))
    assert body["curve_fields"] == list(CURVE_FIELDS) and row.status_code == 200
