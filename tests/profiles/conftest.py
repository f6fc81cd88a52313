"""The test profile's table row, added for each test and removed after it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from omnid.profiles import PROFILES
from tests.profiles import silent


@pytest.fixture
def silent_profile() -> Iterator[str]:
    """Register the ``silent`` profile (one row of the table) for one test."""
    silent.register()
    try:
        yield silent.NAME
    finally:
        PROFILES.pop(silent.NAME, None)
