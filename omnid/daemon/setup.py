"""What the daemon composes: :class:`DaemonSetup` (bus, clock, robots, services) and the
:class:`Notifier` it reports to; :func:`omnid.daemon.runner.setup_from_config` builds a setup."""

from __future__ import annotations

import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import can

from omnid.daemon.params import BusParams, DaemonParams
from omnid.daemon.profile import RobotSetup
from omnid.daemon.service import Service
from omnid.daemon.transport import BusSpec
from omnid.nodes import FirmwareParams
from omnid.physics import RobotParams
from omnid.protocol import Protocol

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.nodes.cia402 import Cia402Params


class Notifier(typing.Protocol):
    """What the daemon needs of :class:`omnid.sdnotify.SdNotifier`."""

    @property
    def enabled(self) -> bool: ...
    @property
    def watchdog_interval_s(self) -> float | None: ...
    def ready(self, status: str | None = None) -> bool: ...
    def status(self, text: str) -> bool: ...
    def watchdog_if_due(self, now_s: float) -> bool: ...
    def stopping(self) -> bool: ...


@dataclass
class DaemonSetup:
    """Everything the daemon composes; :func:`omnid.daemon.runner.setup_from_config` builds it."""

    bus: BusParams
    daemon: DaemonParams
    robot: RobotParams
    firmware: FirmwareParams
    protocol: Protocol
    protocol_name: str = "omnid.dbc"
    bus_kwargs: dict[str, object] = field(default_factory=dict)  #: merged over ``bus.args``
    config: Config | None = None
    services: Sequence[Service] = ()
    notifier: Notifier | None = None
    bus_factory: Callable[[], can.BusABC] | None = None  #: instead of ``can.Bus(...)``
    profile: str = "dbc"  #: ``protocol.profile``: "dbc" or "cia402"
    cia402: Cia402Params | None = None  #: the ``[cia402]`` section (profile "cia402")
    #: named robots of a team (the fields above then serve only daemon-wide values); () = one
    team: Sequence[RobotSetup] = ()

    @property
    def spec(self) -> BusSpec:
        """The bus to open (the first robot's channel)."""
        return self.spec_for(self.members()[0].channel)

    def spec_for(self, channel: str) -> BusSpec:
        """The bus of ``channel`` (interface and arguments are daemon-wide)."""
        return BusSpec(self.bus.interface, channel, {**self.bus.kwargs, **self.bus_kwargs})

    def members(self) -> tuple[RobotSetup, ...]:
        """The robots to compose: the team, or the single unnamed robot of the fields above."""
        if self.team:
            return tuple(self.team)
        return (
            RobotSetup(
                None,
                self.bus.channel,
                self.robot,
                self.firmware,
                self.protocol,
                self.protocol_name,
                self.profile,
                self.cia402,
            ),
        )
