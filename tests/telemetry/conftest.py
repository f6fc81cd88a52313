"""Fixtures of the telemetry tests: free loopback endpoints, a zenoh client session, and a
check that no virtual bus or telemetry thread is left behind."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import can.interfaces.virtual as virtual
import pytest
import zenoh

from omnid.telemetry.session import SessionSpec, open_session

_THREADS = ("omnid-zenoh", "omnid-can-rx")


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a telemetry publisher thread behind."""
    before = set(virtual.channels)
    yield
    leaked = [ch for ch in virtual.channels if ch not in before]
    with virtual.channels_lock:
        for ch in leaked:
            del virtual.channels[ch]
    for t in threading.enumerate():
        if t.name.startswith(_THREADS):
            t.join(1.0)
    threads = [t.name for t in threading.enumerate() if t.name.startswith(_THREADS)]
    assert not leaked, f"virtual buses left open: {leaked}"
    assert not threads, f"threads left running: {threads}"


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
