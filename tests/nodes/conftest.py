"""Fixtures of the firmware tests."""

from __future__ import annotations

import pytest

from tests.nodes.nodes_rig import Rig


@pytest.fixture
def rig() -> Rig:
    """A booted rig with slow periodic frames."""
    r = Rig()
    r.boot()
    return r
