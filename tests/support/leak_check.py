"""The check each layer's tests run after every test: nothing of an emulator left behind.

A python-can ``virtual`` bus the test opened and did not shut down, or a thread whose name
starts with one of the layer's prefixes and does not end within ``join_s``, fails the test.
Leaked buses are removed either way, so one leak does not fail the tests after it.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

import can.interfaces.virtual as virtual


@contextlib.contextmanager
def nothing_left_open(threads: tuple[str, ...], join_s: float = 1.0) -> Iterator[None]:
    """Around one test: fail it for a leaked virtual bus or a thread named ``threads*``."""
    before = set(virtual.channels)
    yield
    for t in threading.enumerate():
        if t.name.startswith(threads):
            t.join(join_s)
    leaked = {ch: len(qs) for ch, qs in virtual.channels.items() if ch not in before}
    with virtual.channels_lock:
        for ch in leaked:
            del virtual.channels[ch]
    running = [t.name for t in threading.enumerate() if t.name.startswith(threads)]
    assert not leaked, f"test left virtual buses open: {leaked}"
    assert not running, f"test left threads running: {running}"
