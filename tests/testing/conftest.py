"""Fixtures of the plugin's own tests: a check that nothing is left running."""

from __future__ import annotations

from collections.abc import Iterator

import can.interfaces.virtual as virtual
import pytest

from tests.testing.hil_helpers import omnid_threads


@pytest.fixture(autouse=True)
def nothing_left_running() -> Iterator[None]:
    """Fail a test that leaves an emulator thread or a virtual bus of an emulator open."""
    before = {ch for ch in virtual.channels if virtual.channels[ch]}
    yield
    left = {ch: len(q) for ch, q in virtual.channels.items() if q and ch not in before}
    assert not left, f"virtual buses left open: {left}"
    assert not omnid_threads(), f"threads left running: {omnid_threads()}"
