"""The browser tests share one system and one Chromium: ``hne up`` (API, embedded Redis, a
worker) started once for the suite and Chromium launched once, each test on a page in a
browser context of its own (no cookie, storage or stream of another test's). Every test
makes the runs it reads and finds them by id or by a name only it uses, so none depends on
what another left in the system. Under pytest-xdist they form one group (tests/conftest.py),
so they run in one process, in their modules' order, and share these."""

from __future__ import annotations

import pytest

from harness.system import chromium_process, page_in, running_system


@pytest.fixture(scope="session")
def system(tmp_path_factory):
    with running_system(tmp_path_factory.mktemp("dashboard")) as running:
        yield running


@pytest.fixture(scope="session")
def chromium_browser():
    with chromium_process() as browser:
        yield browser


@pytest.fixture
def browser(chromium_browser, system):
    with page_in(chromium_browser, system.base) as session:
        yield session
