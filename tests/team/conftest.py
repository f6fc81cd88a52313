"""Fixtures of the team tests: unique virtual channels, and a check that no bus is left open."""

from __future__ import annotations

import itertools
import os
import socket
import threading
from collections.abc import Callable, Iterator

import can.interfaces.virtual as virtual
import pytest

_ids = itertools.count()
_THREADS = ("omnid-can-rx", "omnid-zenoh")


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    """Fail any test that leaves a python-can virtual bus or a daemon reader thread behind."""
    before = set(virtual.channels)
    yield
    leaked = {ch: len(qs) for ch, qs in virtual.channels.items() if ch not in before}
    with virtual.channels_lock:
        for ch in leaked:
            del virtual.channels[ch]
    for t in threading.enumerate():
        if t.name.startswith(_THREADS):
            t.join(1.0)
    assert not leaked, f"test left virtual buses open: {leaked}"
    assert not [t.name for t in threading.enumerate() if t.name.startswith(_THREADS)]


@pytest.fixture
def endpoint() -> str:
    """A free loopback endpoint for the daemon's zenoh session."""
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def new_channel() -> Callable[[], str]:
    """Call it for a virtual channel name no other test uses."""
    return lambda: f"team-{os.getpid()}-{next(_ids)}"
