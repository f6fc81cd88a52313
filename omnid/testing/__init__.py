"""Hardware-in-the-loop testing of a robot's own software against omnid (pytest plugin).

``pip install omnid`` registers :mod:`omnid.testing.plugin` through the ``pytest11`` entry
point, so every pytest session gets the ``omnid_emulator`` fixture, the ``omnid`` marker and
the ``--omnid-*`` options (docs/testing-your-software.md). This package stays cheap to import:
the emulator (python-can, numpy, the daemon) is loaded only when a fixture is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from omnid.testing.truth import GroundTruth, Pose, Twist, WheelTruth

if TYPE_CHECKING:
    from omnid.testing.capture import Capture, CapturedFrame
    from omnid.testing.emulator import Emulator
    from omnid.testing.factory import EmulatorFactory, start_emulator
    from omnid.testing.options import EmulatorError, EmulatorOptions

__all__ = [
    "Capture",
    "CapturedFrame",
    "Emulator",
    "EmulatorError",
    "EmulatorFactory",
    "EmulatorOptions",
    "GroundTruth",
    "Pose",
    "Twist",
    "WheelTruth",
    "start_emulator",
]

_LAZY = {
    "Capture": "omnid.testing.capture",
    "CapturedFrame": "omnid.testing.capture",
    "Emulator": "omnid.testing.emulator",
    "EmulatorError": "omnid.testing.options",
    "EmulatorOptions": "omnid.testing.options",
    "EmulatorFactory": "omnid.testing.factory",
    "start_emulator": "omnid.testing.factory",
}


def __getattr__(name: str) -> Any:
    """Load the heavy names on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'omnid.testing' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module), name)
