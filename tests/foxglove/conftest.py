"""Fixtures of the Foxglove tests: no virtual bus or bridge thread left behind."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.support import leak_check


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a bridge thread behind."""
    with leak_check.nothing_left_open(("omnid-fg", "omnid-zenoh", "omnid-record"), join_s=1.0):
        yield
