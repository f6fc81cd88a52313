"""Fixtures of the plugin's own tests: pytester, and a check that nothing is left running."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import can
import can.interfaces.virtual as virtual
import pytest

pytest_plugins = ["pytester"]


def omnid_threads() -> list[str]:
    """Threads an emulator starts (the daemon's loop and its bus reader)."""
    return [
        t.name
        for t in threading.enumerate()
        if t.name.startswith("omnid-testing-") or t.name == "omnid-can-rx"
    ]


@pytest.fixture(autouse=True)
def nothing_left_running() -> Iterator[None]:
    """Fail a test that leaves an emulator thread or a virtual bus of an emulator open."""
    before = {ch for ch in virtual.channels if virtual.channels[ch]}
    yield
    left = {ch: len(q) for ch, q in virtual.channels.items() if q and ch not in before}
    assert not left, f"virtual buses left open: {left}"
    assert not omnid_threads(), f"threads left running: {omnid_threads()}"


def command(node: int, rpm: float, counter: int, mode: int = 1) -> can.Message:
    """``MC{node}_Command``: target speed 0.1 rpm int32, mode, rolling counter."""
    data = round(rpm * 10).to_bytes(4, "little", signed=True) + bytes([mode, counter, 0, 0])
    return can.Message(arbitration_id=0x200 + node, data=data, is_extended_id=False)
