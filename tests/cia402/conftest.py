"""Fixtures of the CANopen profile tests."""

from __future__ import annotations

import pytest

from tests.cia402.cia402_rig import Rig


@pytest.fixture
def rig() -> Rig:
    """Three drives (IDs 1, 2, 3), booted: pre-operational."""
    r = Rig()
    r.boot()
    return r
