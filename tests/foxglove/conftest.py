"""Fixtures of the Foxglove tests: no virtual bus or bridge thread left behind."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import can.interfaces.virtual as virtual
import pytest

_THREADS = ("omnid-fg", "omnid-zenoh", "omnid-record")


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a bridge thread behind."""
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
