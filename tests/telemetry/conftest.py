"""Fixtures of the telemetry tests: free loopback endpoints, a zenoh client session, and a
check that no virtual bus or telemetry thread is left behind."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import leak_check
import pytest
import zenoh

from omnid.telemetry.session import SessionSpec, open_session


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a telemetry publisher thread behind."""
    with leak_check.nothing_left_open(("omnid-zenoh", "omnid-can-rx"), join_s=1.0):
        yield


@pytest.fixture
def endpoint() -> str:
    """A free loopback endpoint for the daemon's zenoh session."""
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def client(endpoint: str) -> Iterator[zenoh.Session]:
    """A client session connected to ``endpoint`` (scouting off), closed after the test."""
    session = open_session(SessionSpec(connect=(endpoint,)))
    with session:
        yield session
