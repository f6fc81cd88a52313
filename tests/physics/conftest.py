"""Fixtures of the physics tests (the paper scenario is simulated once per session)."""

from __future__ import annotations

import pytest

from omnid.physics import RobotParams
from tests.physics.physics_rig import Trace, drive


@pytest.fixture(scope="session")
def paper() -> RobotParams:
    return RobotParams()


@pytest.fixture(scope="session")
def paper_trace(paper: RobotParams) -> Trace:
    """The paper's experiment: from rest to (2 m/s, 0, 0), 3 s."""
    return drive(paper, (2.0, 0.0, 0.0), 3.0)
