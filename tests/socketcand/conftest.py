"""Fixtures of the socketcand tests: unique channels, and nothing (bus, thread) left open."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import pytest

from tests.support import leak_check

_ids = itertools.count()


@pytest.fixture(autouse=True)
def nothing_left_open() -> Iterator[None]:
    """Fail a test that leaves a virtual bus or a server thread behind."""
    with leak_check.nothing_left_open(
        ("omnid-socketcand", "omnid-can-rx", "test-daemon"), join_s=2.0
    ):
        yield


@pytest.fixture
def channel() -> str:
    """A virtual channel name no other test uses."""
    return f"omnid-scd-{next(_ids)}"
