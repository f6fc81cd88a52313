"""omnid's parts by name: the config sections and the service providers of ``omnid run``.

The one place that names them; each row is a module and attribute, imported on first use, so
the layers below (``config`` reads the sections) point at names, not at the packages above
them. Drive profiles have their own table, :data:`omnid.profiles.PROFILES`.
"""

from __future__ import annotations

import functools
import importlib
from typing import Any

#: (section, module, attribute) of each config section's dataclass; fields of dataclasses
#: sharing a section are disjoint. The physics sections come first, from their own table.
SECTION_ROWS: tuple[tuple[str, str, str], ...] = (
    ("bus", "omnid.daemon.params", "BusParams"),
    ("daemon", "omnid.daemon.params", "DaemonParams"),
    ("controller", "omnid.nodes.firmware_params", "FirmwareParams"),
    ("protocol", "omnid.protocol.roles", "ProtocolParams"),
    ("telemetry", "omnid.telemetry.params", "TelemetryParams"),
    ("socketcand", "omnid.socketcand.params", "SocketcandParams"),
    ("cia402", "omnid.nodes.cia402.params", "Cia402Params"),
    ("foxglove", "omnid.foxglove.params", "FoxgloveParams"),
    ("field", "omnid.physics.world_params", "FieldParams"),
    ("ball", "omnid.physics.world_params", "BallParams"),
    ("kicker", "omnid.physics.world_params", "KickerParams"),
    ("kicker", "omnid.nodes.kicker", "KickerBoardParams"),
    ("sensors", "omnid.physics.sensors", "SensorParams"),
)

#: Modules whose ``PROVIDER`` plugs a service into ``omnid run``; a missing module is skipped.
PROVIDER_MODULES: tuple[str, ...] = (
    "omnid.telemetry.provider",
    "omnid.socketcand.provider",
    "omnid.foxglove.provider",
)


@functools.cache
def config_sections() -> tuple[tuple[str, type], ...]:
    """Every (section name, dataclass) pair: the physics sections, then :data:`SECTION_ROWS`."""
    from omnid.physics.robot_params import PHYSICS_SECTIONS

    rows = [(name, getattr(importlib.import_module(m), a)) for name, m, a in SECTION_ROWS]
    return (*PHYSICS_SECTIONS, *rows)


def __getattr__(name: str) -> Any:
    if name == "SECTIONS":  # the pairs, for code that iterates them
        return list(config_sections())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
