"""The dashboard's files go out compressed and revalidated; the API's answers are untouched."""

from __future__ import annotations

import gzip
from pathlib import Path

from backend.frontend import plotly_bundle
from tests.backend.factories import make_client

FRONTEND = Path(__file__).resolve().parents[2] / "frontend"


def test_plotly_goes_out_gzipped_once_and_then_as_a_304_of_its_etag(tmp_path):
    with make_client(f"sqlite:///{tmp_path / 'hne.db'}", frontend_dir=FRONTEND) as client:
        zipped = client.get("/vendor/plotly.min.js", headers={"Accept-Encoding": "gzip"})
        plain = client.get("/vendor/plotly.min.js", headers={"Accept-Encoding": "identity"})
        again = client.get("/vendor/plotly.min.js",
                           headers={"If-None-Match": zipped.headers["etag"]})
    raw = plotly_bundle().read_bytes()
    assert zipped.headers["content-encoding"] == "gzip"
    assert int(zipped.headers["content-length"]) < len(raw) / 3  # 4.8 MB to well under 1.6
    assert zipped.content == raw  # httpx undoes the encoding
    assert "content-encoding" not in plain.headers and plain.content == raw
    assert again.status_code == 304 and "max-age=86400" in again.headers["cache-control"]


def test_the_pages_scripts_are_gzipped_and_revalidated_and_the_api_is_left_alone(tmp_path):
    with make_client(f"sqlite:///{tmp_path / 'hne.db'}", frontend_dir=FRONTEND) as client:
        script = client.get("/js/charts.js", headers={"Accept-Encoding": "gzip"})
        unchanged = client.get("/js/charts.js", headers={"If-None-Match": script.headers["etag"]})
        page = client.get("/", headers={"Accept-Encoding": "gzip"})
        api = client.get("/api/v1/schema/config", headers={"Accept-Encoding": "gzip"})
    assert script.headers["content-encoding"] == "gzip"
    assert script.headers["cache-control"] == "no-cache" and script.headers["etag"]
    assert script.content == (FRONTEND / "js" / "charts.js").read_bytes()
    assert unchanged.status_code == 304
    assert page.status_code == 200 and "<html" in page.text.lower()
    assert "content-encoding" not in api.headers and api.status_code == 200
    assert len(gzip.compress(api.content)) < len(api.content)  # it could have been: it is not


def test_the_api_docs_pages_load_their_scripts_from_this_server(tmp_path):
    """/docs and /redoc name only this server's files (FastAPI's defaults name a CDN)."""
    import re

    with make_client(f"sqlite:///{tmp_path / 'hne.db'}") as client:
        pages = {url: client.get(url) for url in ("/docs", "/redoc")}
        assets = {src: client.get(src, headers={"Accept-Encoding": "gzip"})
                  for page in pages.values()
                  for src in re.findall(r'(?:src|href)="([^"]+)"', page.text)}
        redirect = client.get("/docs/oauth2-redirect")
    assert all(page.status_code == 200 for page in pages.values())
    assert assets and all(src.startswith("/docs-assets/") for src in assets), list(assets)
    assert all(a.status_code == 200 and len(a.content) > 1000 for a in assets.values())
    assert assets["/docs-assets/swagger-ui-bundle.js"].headers["content-encoding"] == "gzip"
    assert redirect.status_code == 200
