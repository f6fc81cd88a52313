"""Drive profiles by name: the kinds of motor-controller node a robot's bus can carry.

``protocol.profile`` (and ``omnid run --profile``) names a row of :data:`PROFILES`; the row
names the module and attribute of its :class:`~omnid.profiles.base.DriveProfile`, imported on
first use, the way python-can resolves its ``BACKENDS`` table. A new profile is a module with a
``PROFILE`` plus one row here (a test may add a row at run time). Nothing outside a profile's
own module compares profile names. Pure: this module imports no profile until asked.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.profiles.base import DriveConfig, DriveProfile

#: profile name -> (module, attribute) of its DriveProfile
PROFILES: dict[str, tuple[str, str]] = {
    "dbc": ("omnid.profiles.dbc", "PROFILE"),
    "cia402": ("omnid.profiles.cia402", "PROFILE"),
}


def resolve(name: str) -> DriveProfile:
    """The profile ``name`` names; ValueError naming the known ones when there is none."""
    try:
        module, attribute = PROFILES[name]
    except KeyError:
        known = ", ".join(PROFILES)
        raise ValueError(f"profile {name!r}: not available; one of {known}") from None
    profile: DriveProfile = getattr(importlib.import_module(module), attribute)
    return profile


def configured_drive(config: Config) -> DriveConfig:
    """The drive of the robot whose configuration is ``config`` (its ``protocol.profile``)."""
    return resolve(str(config.value("protocol.profile"))).configure(config)


__all__ = ["PROFILES", "configured_drive", "resolve"]
