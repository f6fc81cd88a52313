"""Fixtures of the daemon tests: unique virtual channels, and a check that no bus is left open."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Iterator

import can
import can.interfaces.virtual as virtual
import pytest

_ids = itertools.count()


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
        if t.name == "omnid-can-rx":
            t.join(0.5)
    readers = [t for t in threading.enumerate() if t.name == "omnid-can-rx"]
    assert not leaked, f"test left virtual buses open: {leaked}"
    assert not readers, "test left a daemon reader thread running"


@pytest.fixture
def channel() -> str:
    """A virtual channel name no other test uses."""
    return f"omnid-test-{next(_ids)}"


@pytest.fixture
def host(channel: str) -> Iterator[can.BusABC]:
    """The host side: robot software on the same virtual channel."""
    bus = can.Bus(interface="virtual", channel=channel)
    yield bus
    bus.shutdown()
