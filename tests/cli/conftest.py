"""CLI test fixtures: the physics sections registered, until physics registers them itself."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from omnid.config import sections


def register_physics(mp: pytest.MonkeyPatch) -> None:
    """Make sure the physics dataclasses are config sections."""
    from omnid.physics import PHYSICS_SECTIONS

    registered = {cls for _, cls in sections.SECTIONS}
    missing = [(s, c) for s, c in PHYSICS_SECTIONS if c not in registered]
    if missing:
        mp.setattr(sections, "SECTIONS", missing + list(sections.SECTIONS))


@pytest.fixture(autouse=True)
def _no_omnid_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests see no OMNID_* variables from the environment they run in."""
    for name in list(os.environ):
        if name.startswith("OMNID_"):
            monkeypatch.delenv(name)


@pytest.fixture
def physics_sections(monkeypatch: pytest.MonkeyPatch) -> None:
    register_physics(monkeypatch)


@pytest.fixture(scope="module")
def physics_module() -> Iterator[None]:
    """Module-scoped variant, for module-scoped fixtures that run the CLI once."""
    mp = pytest.MonkeyPatch()
    register_physics(mp)
    yield
    mp.undo()
