"""Fixtures of the team tests: unique virtual channels, and a check that no bus is left open."""

from __future__ import annotations

import itertools
import os
import socket
from collections.abc import Callable, Iterator

import leak_check
import pytest

_ids = itertools.count()


def free_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    """Fail any test that leaves a python-can virtual bus or a daemon reader thread behind."""
    with leak_check.nothing_left_open(("omnid-can-rx", "omnid-zenoh"), join_s=1.0):
        yield


@pytest.fixture
def endpoint() -> str:
    """A free loopback endpoint for the daemon's zenoh session."""
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
def new_channel() -> Callable[[], str]:
    """Call it for a virtual channel name no other test uses."""
    return lambda: f"team-{os.getpid()}-{next(_ids)}"
