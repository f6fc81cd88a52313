"""Fixtures of the team tests: unique virtual channels, and a check that no bus is left open."""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator

import pytest

from tests.support import leak_check

_ids = itertools.count()


@pytest.fixture(autouse=True)
def no_bus_left_open() -> Iterator[None]:
    """Fail any test that leaves a python-can virtual bus or a daemon reader thread behind."""
    with leak_check.nothing_left_open(("omnid-can-rx", "omnid-zenoh"), join_s=1.0):
        yield


@pytest.fixture
def new_channel() -> Callable[[], str]:
    """Call it for a virtual channel name no other test uses."""
    return lambda: f"team-{os.getpid()}-{next(_ids)}"
