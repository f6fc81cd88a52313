"""Fixtures of the telemetry tests: a zenoh client session on ``endpoint`` (tests/conftest.py),
and a check that no virtual bus or telemetry thread is left behind."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh

from omnid.telemetry.session import SessionSpec, open_session
from tests.support import leak_check


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a telemetry publisher thread behind."""
    with leak_check.nothing_left_open(("omnid-zenoh", "omnid-can-rx"), join_s=1.0):
        yield


@pytest.fixture
def client(endpoint: str) -> Iterator[zenoh.Session]:
    """A client session connected to ``endpoint`` (scouting off), closed after the test."""
    session = open_session(SessionSpec(connect=(endpoint,)))
    with session:
        yield session
