"""One robot of the daemon: which bank its profile builds, and the frames the daemon watches.

:class:`RobotSetup` is what the daemon composes per robot (a single robot is a team of one,
unnamed); :func:`build_slot` builds its bank on ``DriveView(robots, index)`` and derives the
keys the daemon needs from it: the feedback frames that mark jitter and READY, the Sync that
advances lockstep time, the ticks per Sync, and the frame IDs only this robot uses
(:func:`own_ids`, which :func:`check_channels` compares between robots of one channel).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.daemon.clock import ticks_per_period
from omnid.daemon.events import EventSink
from omnid.daemon.stats import Counters
from omnid.nodes import DriveView, FirmwareParams, NodeBank
from omnid.nodes.drive_bank import DriveBank
from omnid.protocol import CanFrame, Feedback, FrameKind, Protocol, Sync

if TYPE_CHECKING:
    from omnid.nodes.cia402 import Cia402Bank, Cia402Params
    from omnid.physics import RobotParams, Robots

FrameKey = tuple[int, bool]


@dataclass(frozen=True)
class RobotSetup:
    """One robot's parameters, protocol and channel (``name`` None: the single unnamed robot)."""

    name: str | None
    channel: str
    robot: RobotParams
    firmware: FirmwareParams
    protocol: Protocol
    protocol_name: str = "omnid.dbc"
    profile: str = "dbc"  #: ``protocol.profile``: "dbc" or "cia402"
    cia402: Cia402Params | None = None

    @property
    def label(self) -> str:
        """``robot b`` (or ``robot`` when unnamed), for messages."""
        return f"robot {self.name}" if self.name else "robot"


def _frame_key(frame: CanFrame) -> FrameKey:
    return frame.can_id, frame.is_extended


def _cia402_params(setup: RobotSetup) -> Cia402Params:
    from omnid.nodes.cia402 import Cia402Params

    return setup.cia402 or Cia402Params()


class DriveSlot:
    """A robot's bank and what the daemon watches on it; ``index`` is its row of the batch."""

    def __init__(self, setup: RobotSetup, robots: Robots, index: int, counters: Counters) -> None:
        self.setup = setup
        self.index = index
        self.name = setup.name
        self.channel = setup.channel
        #: this robot's node events only (the daemon's sink gets them too)
        self.events = EventSink(counters, count=None)
        view = DriveView(robots, index)
        rate_hz = float(setup.robot.controller.rate_hz)
        self.canopen: Cia402Bank | None = None
        self.bank: DriveBank
        if setup.profile == "cia402":
            from omnid.nodes.cia402 import Cia402Bank
            from omnid.protocol.files import cia402_eds_text

            self.bank = self.canopen = Cia402Bank(
                _cia402_params(setup),
                view,
                setup.firmware,
                setup.robot.controller,
                cia402_eds_text(),
            )
            self.feedback_keys = self.canopen.feedback_keys  # heartbeats: TPDOs need a SYNC
            self.sync_key: FrameKey | None = (self.canopen.sync_cob_id(), False)
            self.jitter_period_s = self.canopen.heartbeat_period_s()
        else:
            proto = setup.protocol
            self.bank = bank = NodeBank(proto, view, setup.firmware, setup.robot.controller)
            self.feedback_keys = (
                frozenset(_frame_key(proto.encode(Feedback(n, 0, 0.0, 0.0))) for n in bank.nodes)
                if proto.supports(FrameKind.FEEDBACK)
                else frozenset()
            )
            self.sync_key = (
                _frame_key(proto.encode(Sync(None))) if proto.supports(FrameKind.SYNC) else None
            )
            self.jitter_period_s = setup.firmware.feedback_period_s
        self._ticks_per_sync = ticks_per_period(setup.firmware.feedback_period_s, rate_hz)
        self._rate_hz = rate_hz

    def ticks_per_sync(self) -> int:
        """Lockstep ticks per Sync: one feedback period, or CANopen's cycle period 0x1006."""
        if self.canopen is not None:
            return self.canopen.ticks_per_sync(self._rate_hz)
        return self._ticks_per_sync

    def is_sync(self, frame: CanFrame) -> bool:
        """Whether ``frame`` is this robot's Sync."""
        if self.canopen is not None:
            return self.canopen.is_sync(frame)
        return _frame_key(frame) == self.sync_key and isinstance(
            self.setup.protocol.decode(frame), Sync
        )

    def nodes_text(self) -> str:
        """``nodes 1,2,3`` or ``CANopen node IDs 4,5,6``."""
        if self.canopen is not None:
            ids = ",".join(str(n.node_id) for n in self.canopen.nodes.values())
            return f"CANopen CiA 402 drives, node IDs {ids}"
        return "nodes " + ",".join(str(n) for n in sorted(self.bank.states()))


def own_ids(setup: RobotSetup) -> frozenset[int]:
    """The frame IDs only this robot uses on its channel.

    DBC profile: every ID of its protocol (``protocol.id_offset`` moves them all, Sync and
    CommandAll included). CiA 402: the COB-IDs of its node IDs; NMT (0x000) and SYNC (0x080)
    are broadcasts every CANopen node on a bus shares, so they are not counted.
    """
    if setup.profile == "cia402":
        from omnid.protocol.canopen.cobid import (
            EMCY_BASE,
            HEARTBEAT_BASE,
            RPDO_BASES,
            SDO_RX_BASE,
            SDO_TX_BASE,
            TPDO_BASES,
        )

        bases = (EMCY_BASE, HEARTBEAT_BASE, SDO_RX_BASE, SDO_TX_BASE, *TPDO_BASES, *RPDO_BASES)
        return frozenset(b + n for n in _cia402_params(setup).node_ids for b in bases)
    return frozenset(e.frame_id for e in setup.protocol.entries)


def check_channels(setups: Sequence[RobotSetup]) -> None:
    """Raise ValueError when two robots on one channel use a frame ID both (the message names
    the robots, the channel and the first shared IDs)."""
    seen: list[tuple[RobotSetup, frozenset[int]]] = []
    for setup in setups:
        ids = own_ids(setup)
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
