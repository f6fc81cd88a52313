"""How ``omnid identify`` reads the logs of each drive profile: decode, then the drive to replay.

:func:`log_reader` maps a configured drive (:class:`~omnid.profiles.base.DriveConfig`) to its
reader by the drive's type (``functools.singledispatch``), so nothing here compares profile
names; a profile without a reader is refused with a clear error. The replay builds every
candidate's bank from :meth:`LogReader.replay_drive` through the profile's own ``build``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, cast

from omnid.errors import UsageError
from omnid.identify.cia402_log import decode_cia402_log
from omnid.identify.decoded import LogData, decode_log
from omnid.identify.logs import FrameLog
from omnid.identify.replay import SUPERVISION_S, DecodedOnce
from omnid.profiles.base import DriveConfig
from omnid.profiles.cia402 import Cia402Drive, Cia402Unit
from omnid.profiles.dbc import DbcDrive
from omnid.protocol import Protocol as FrameProtocol

if TYPE_CHECKING:
    from omnid.nodes import DriveView, FirmwareParams
    from omnid.physics.params import ControllerParams


class LogReader(Protocol):
    """Reads one profile's logs."""

    @property
    def service_period_s(self) -> float:
        """How often the replay runs the banks' periodic work between inputs (0: every tick)."""
        ...

    def decode(self, log: FrameLog) -> LogData:
        """The host's frames and the drives' measurements; UsageError naming what is wrong."""
        ...

    def replay_drive(self, data: LogData) -> DriveConfig:
        """The drive each candidate's bank is built from."""
        ...


@dataclass(frozen=True)
class DbcReader:
    """A DBC log: the configured protocol (omnid.dbc, or a user's DBC with its roles)."""

    drive: DbcDrive
    service_period_s: float = SUPERVISION_S

    def decode(self, log: FrameLog) -> LogData:
        return decode_log(log, self.drive.protocol)

    def replay_drive(self, data: LogData) -> DbcDrive:
        """The drive with each logged frame decoded once for every row's bank."""
        once = DecodedOnce(self.drive.protocol, [f for _t, f in data.inputs])
        return DbcDrive(cast(FrameProtocol, once), self.drive.description)


@dataclass(frozen=True)
class Cia402Reader:
    """A CANopen log of the ``[cia402]`` drives; the drives ramp and take their CSV target in
    their periodic work, so the replay runs it every controller tick."""

    drive: Cia402Drive
    #: per wheel, to turn a torque actual 0x6077 into amps
    torque_constant_nm_per_a: tuple[float, float, float]
    service_period_s: float = 0.0

    def decode(self, log: FrameLog) -> LogData:
        from omnid.protocol.files import cia402_eds_text

        return decode_cia402_log(
            log, self.drive.params.node_ids, cia402_eds_text(), self.torque_constant_nm_per_a
        )

    def replay_drive(self, data: LogData) -> DriveConfig:
        """The drive, its TPDOs muted (the replay reads the same values from the state)."""
        return _MutedCia402(self.drive)


@dataclass(frozen=True)
class _MutedCia402:
    """A :class:`Cia402Drive` whose built bank sends no TPDO (a third of a replay's time)."""

    drive: Cia402Drive

    def __getattr__(self, name: str) -> Any:
        return getattr(self.drive, name)

    def build(
        self, view: DriveView, firmware: FirmwareParams, controller: ControllerParams
    ) -> Cia402Unit:
        unit = self.drive.build(view, firmware, controller)
        unit.bank.mute_tpdos()
        return unit


@functools.singledispatch
def log_reader(drive: Any, torque_constant_nm_per_a: tuple[float, float, float]) -> LogReader:
    """The reader of ``drive``'s logs; UsageError for a profile omnid identify cannot read."""
    raise UsageError(
        f"omnid identify cannot read the logs of drive {type(drive).__name__} "
        f"({getattr(drive, 'description', '?')}): only the dbc and cia402 profiles' logs"
    )


@log_reader.register
def _dbc(drive: DbcDrive, torque_constant_nm_per_a: tuple[float, float, float]) -> LogReader:
    return DbcReader(drive)


@log_reader.register
def _cia402(drive: Cia402Drive, torque_constant_nm_per_a: tuple[float, float, float]) -> LogReader:
    return Cia402Reader(drive, torque_constant_nm_per_a)
