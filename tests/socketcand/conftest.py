"""Fixtures of the socketcand tests: unique channels, and nothing (bus, thread) left open."""

from __future__ import annotations

import itertools
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import can.interfaces.virtual as virtual
import pytest

# the daemon tests' harness (RunningDaemon, frame builders) is reused, not copied
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "daemon"))

_ids = itertools.count()
_THREADS = ("omnid-socketcand", "omnid-can-rx", "test-daemon")


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a server thread behind."""
    before = set(virtual.channels)
    yield
    for t in threading.enumerate():
        if t.name.startswith(_THREADS):
            t.join(2.0)
    leaked = [ch for ch in virtual.channels if ch not in before]
    with virtual.channels_lock:
        for ch in leaked:
            del virtual.channels[ch]
    threads = [t.name for t in threading.enumerate() if t.name.startswith(_THREADS)]
    assert not leaked, f"virtual buses left open: {leaked}"
    assert not threads, f"threads left running: {threads}"


@pytest.fixture
def channel() -> str:
    """A virtual channel name no other test uses."""
    return f"omnid-scd-{next(_ids)}"
