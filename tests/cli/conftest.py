"""CLI test fixtures."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(autouse=True)
def _no_omnid_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests see no OMNID_* variables from the environment they run in."""
    for name in list(os.environ):
        if name.startswith("OMNID_"):
            monkeypatch.delenv(name)
