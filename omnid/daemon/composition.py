"""What the daemon composes: :class:`DaemonSetup`, the :class:`RobotSetup` of each robot, and
the :class:`Notifier` it reports to. :func:`omnid.daemon.from_config.setup_from_config` builds a
setup from a configuration; a single robot is the team of one, unnamed."""

from __future__ import annotations

import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import can

from omnid.daemon.params import BusParams, DaemonParams
from omnid.daemon.service import Service
from omnid.daemon.transport import BusSpec

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.nodes import FirmwareParams
    from omnid.physics import RobotParams
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams
    from omnid.profiles.base import AuxiliaryNodes, DriveConfig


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


@dataclass(frozen=True)
class RobotSetup:
    """One robot: its channel, parameters, drive (of its profile) and auxiliary node groups."""

    name: str | None  #: its team name; None for the single unnamed robot
    channel: str
    robot: RobotParams
    firmware: FirmwareParams
    drive: DriveConfig
    auxiliary: tuple[AuxiliaryNodes, ...] = ()
    config: Config | None = None  #: this robot's own merged configuration, when loaded

    @property
    def label(self) -> str:
        """``robot b`` (or ``robot`` when unnamed), for messages."""
        return f"robot {self.name}" if self.name else "robot"

    def own_ids(self) -> frozenset[int]:
        """The frame IDs only this robot uses on its channel (drive and auxiliary nodes)."""
        ids = self.drive.own_ids()
        for aux in self.auxiliary:
            ids |= aux.own_ids()
        return ids


def check_channels(setups: Sequence[RobotSetup]) -> None:
    """Raise ValueError when two robots on one channel use a frame ID both (the message names
    the robots, the channel and the first shared IDs)."""
    seen: list[tuple[RobotSetup, frozenset[int]]] = []
    for setup in setups:
        ids = setup.own_ids()
        for other, other_ids in seen:
            shared = ids & other_ids
            if other.channel == setup.channel and shared:
                first = ", ".join(f"0x{i:03X}" for i in sorted(shared)[:4])
                raise ValueError(
                    f"{setup.label} and {other.label} on channel {setup.channel} both use frame "
                    f"ID(s) {first}: give one a different protocol.id_offset (dbc) or "
                    "cia402.node_ids (cia402), or its own channel"
                )
        seen.append((setup, ids))


@dataclass(frozen=True)
class WorldSetup:
    """The world around the robots (``field.preset`` other than ``none``): one for the daemon."""

    field: FieldParams
    ball: BallParams
    kicker: KickerParams


@dataclass
class DaemonSetup:
    """Everything the daemon composes: daemon-wide values and the robots (never empty)."""

    bus: BusParams
    daemon: DaemonParams
    robots: tuple[RobotSetup, ...]
    bus_kwargs: dict[str, object] = field(default_factory=dict)  #: merged over ``bus.args``
    config: Config | None = None
    services: Sequence[Service] = ()
    notifier: Notifier | None = None
    bus_factory: Callable[[], can.BusABC] | None = None  #: instead of ``can.Bus(...)``
    world: WorldSetup | None = None  #: the field, ball and kicker; None: robots in empty space

    def __post_init__(self) -> None:
        self.robots = tuple(self.robots)
        if not self.robots:
            raise ValueError("DaemonSetup.robots: at least one robot")
        names = [r.name for r in self.robots]
        if len(names) > 1 and (None in names or len(set(names)) != len(names)):
            raise ValueError(f"DaemonSetup.robots: a team's robots need distinct names: {names}")

    @property
    def named(self) -> bool:
        """Whether the robots are a named team (``[team]``), not the single unnamed robot."""
        return self.robots[0].name is not None

    def spec_for(self, channel: str) -> BusSpec:
        """The bus of ``channel`` (interface and arguments are daemon-wide)."""
        return BusSpec(self.bus.interface, channel, {**self.bus.kwargs, **self.bus_kwargs})
