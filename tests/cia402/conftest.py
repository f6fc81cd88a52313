"""Fixtures of the CANopen profile tests."""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import pytest

from tests.cia402.cia402_rig import Rig

if TYPE_CHECKING:
    from omnid.testing import Emulator
    from tests.cia402.canopen_master import Master

#: wall-time bound of an emulator's start (a slow VM runs the imports and the JIT slowly)
START_TIMEOUT_S = float(os.environ.get("OMNID_CIA402_START_TIMEOUT_S", "60"))


@pytest.fixture
def rig() -> Rig:
    """Three drives (IDs 1, 2, 3), booted: pre-operational."""
    r = Rig()
    r.boot()
    return r


@pytest.fixture
def emu(omnid_emulator: Any) -> Emulator:
    """The cia402 profile in the plugin's emulator (in-process, or --omnid-process)."""
    return omnid_emulator(profile="cia402", start_timeout_s=START_TIMEOUT_S)  # type: ignore[no-any-return]


@pytest.fixture
def master(emu: Emulator) -> Iterator[Master]:
    """The tests' ``canopen`` master of drives 1, 2, 3 on the emulator's bus."""
    from tests.cia402.canopen_master import Master  # canopen is optional: only when used

    m = Master(emu.bus_kwargs)
    try:
        yield m
    finally:
        m.close()
