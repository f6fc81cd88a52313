"""Registry of configuration sections: each section is served by one or more dataclasses."""

from __future__ import annotations

from omnid.daemon.params import BusParams, DaemonParams
from omnid.foxglove.params import FoxgloveParams
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.firmware_params import FirmwareParams
from omnid.physics.robot_params import PHYSICS_SECTIONS
from omnid.protocol.roles import ProtocolParams
from omnid.socketcand.params import SocketcandParams
from omnid.telemetry.params import TelemetryParams

# (section name, dataclass) pairs; fields of dataclasses sharing a section are disjoint.
# Each part of omnid adds its own dataclasses here.
SECTIONS: list[tuple[str, type]] = [
    *PHYSICS_SECTIONS,
    ("bus", BusParams),
    ("daemon", DaemonParams),
    ("controller", FirmwareParams),
    ("protocol", ProtocolParams),
    ("telemetry", TelemetryParams),
    ("socketcand", SocketcandParams),
    ("cia402", Cia402Params),
    ("foxglove", FoxgloveParams),
]
