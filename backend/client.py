"""A small Python client of the REST API (httpx), for scripts and the ``hne runs`` verbs."""

from __future__ import annotations

import os
from typing import Any

import httpx

DEFAULT_API_URL = "http://127.0.0.1:8000"
TIMEOUT_S = 30.0


class ClientError(Exception):
    """The API answered with an error; ``fields`` holds its (field, message) pairs."""

    def __init__(self, status: int, detail: Any) -> None:
        self.status = status
        self.fields = []
        if isinstance(detail, list):
            self.fields = [(d.get("field", "?"), d.get("message", "")) for d in detail
                           if isinstance(d, dict)]
        text = "; ".join(f"{f}: {m}" for f, m in self.fields) or str(detail)
        super().__init__(f"HTTP {status}: {text}")


class HNEClient:
    def __init__(self, base_url: str | None = None, token: str | None = None,
                 transport: httpx.BaseTransport | None = None) -> None:
        url = (base_url or os.environ.get("HNE_API_URL") or DEFAULT_API_URL).rstrip("/")
        self.url = url  # what an error names when the API cannot be reached
        token = token if token is not None else os.environ.get("HNE_API_TOKEN")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._http = httpx.Client(base_url=f"{url}/api/v1", headers=headers,
                                  timeout=TIMEOUT_S, transport=transport)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> HNEClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _call(self, method: str, path: str, **kwargs) -> httpx.Response:
        response = self._http.request(method, path, **kwargs)
        if response.status_code >= 400:
            try:
                detail = response.json().get("detail")
            except ValueError:
                detail = response.text
            raise ClientError(response.status_code, detail)
        return response

    def health(self) -> dict:
        return self._call("GET", "/health").json()

    def presets(self) -> list[dict]:
        return self._call("GET", "/presets").json()

    def submit(self, *, preset: str | None = None, config: dict | None = None,
               name: str | None = None, group: str | None = None,
               tags: list[str] | None = None, repeats: int = 1) -> dict:
        body = {"preset": preset, "config": config, "name": name, "group": group,
                "tags": tags or [], "repeats": repeats}
        return self._call("POST", "/runs", json={k: v for k, v in body.items()
                                                 if v is not None}).json()

    def runs(self, **filters: Any) -> dict:
        params = {k: v for k, v in filters.items() if v is not None}
        return self._call("GET", "/runs", params=params).json()

    def run(self, run_id: int) -> dict:
        return self._call("GET", f"/runs/{run_id}").json()

    def control(self, run_id: int, action: str) -> dict:
        """``action``: cancel, pause, resume or clone."""
        return self._call("POST", f"/runs/{run_id}/{action}").json()

    def generations(self, run_id: int, *, since: int | None = None,
                    fields: list[str] | None = None, max_points: int | None = None) -> dict:
        params: dict[str, Any] = {"since": since, "max_points": max_points,
                                  "fields": ",".join(fields) if fields else None}
        return self._call("GET", f"/runs/{run_id}/generations",
                          params={k: v for k, v in params.items() if v is not None}).json()

    def elite(self, run_id: int, generation: int | None = None) -> str:
        """The elite document as JSON text (what ``hne replay`` reads)."""
        which = "latest" if generation is None else str(generation)
        return self._call("GET", f"/runs/{run_id}/elites/{which}").text

    def test(self, run_id: int, generation: int | None = None, episodes: int = 30) -> dict:
        """Ask for a test of a generation's elite (default: the latest) on fresh seeds; the
        one test of that (run, generation, episodes) if it was asked for before."""
        body = {"episodes": episodes, **({} if generation is None else {"generation": generation})}
        return self._call("POST", f"/runs/{run_id}/tests", json=body).json()

    def test_of(self, run_id: int, test_id: int) -> dict:
        return self._call("GET", f"/runs/{run_id}/tests/{test_id}").json()

    def sweep(self, body: dict, *, check: bool = False) -> dict:
        """Create a sweep (SweepCreate), or with ``check`` only its points and estimate."""
        return self._call("POST", "/sweeps-check" if check else "/sweeps", json=body).json()

    def sweeps(self, limit: int = 50) -> dict:
        return self._call("GET", "/sweeps", params={"limit": limit}).json()

    def sweep_of(self, sweep_id: int) -> dict:
        return self._call("GET", f"/sweeps/{sweep_id}").json()

    def sweep_control(self, sweep_id: int, action: str) -> dict:
        """``action``: cancel, pause or resume."""
        return self._call("POST", f"/sweeps/{sweep_id}/{action}").json()
