"""Fixtures of the daemon tests: unique virtual channels, and a check that no bus is left open."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import can
import pytest

from tests.support import leak_check

_ids = itertools.count()


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    """Fail any test that leaves a python-can virtual bus or a daemon reader thread behind."""
    with leak_check.nothing_left_open(("omnid-can-rx",), join_s=0.5):
        yield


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
