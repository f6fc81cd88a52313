"""The ``cia402`` profile: each wheel's controller a CANopen CiA 301 / CiA 402 servo drive
(section ``[cia402]``; the object dictionary is the shipped ``cia402.eds``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes.cia402 import Cia402Bank, Cia402Params
from omnid.protocol.canopen.cobid import (
    EMCY_BASE,
    HEARTBEAT_BASE,
    RPDO_BASES,
    SDO_RX_BASE,
    SDO_TX_BASE,
    TPDO_BASES,
)
from omnid.protocol.files import CIA402_EDS_NAME

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.nodes import DriveView, FirmwareParams
    from omnid.physics.params import ControllerParams
    from omnid.profiles.base import AuxiliaryNodes, FrameKey
    from omnid.protocol import CanFrame

#: every COB-ID base of one node; NMT (0x000) and SYNC (0x080) are broadcasts, not owned
_NODE_BASES = (EMCY_BASE, HEARTBEAT_BASE, SDO_RX_BASE, SDO_TX_BASE, *TPDO_BASES, *RPDO_BASES)
#: the EDS default of the communication cycle period 0x1006: lockstep time per SYNC, s
EDS_CYCLE_S = 0.001


class Cia402Unit:
    """The built drive: a :class:`~omnid.nodes.cia402.Cia402Bank`; SYNCs are answered as they
    arrive (the channel is read by the transport's thread)."""

    answers_sync_at_once = True
    has_sync = True

    def __init__(self, bank: Cia402Bank) -> None:
        self.bank = bank

    @property
    def feedback_keys(self) -> frozenset[FrameKey]:
        """The heartbeats (TPDOs need a SYNC), on the nodes' current IDs (LSS may move one)."""
        return self.bank.feedback_keys

    @property
    def jitter_period_s(self) -> float:
        """The producer heartbeat period 0x1017."""
        return self.bank.heartbeat_period_s()

    def is_sync(self, frame: CanFrame) -> bool:
        """Whether ``frame`` is a SYNC (COB-ID 0x1005)."""
        return self.bank.is_sync(frame)

    def ticks_per_sync(self, rate_hz: float) -> int:
        """From the communication cycle period 0x1006."""
        return self.bank.ticks_per_sync(rate_hz)

    def nodes_text(self) -> str:
        """``CANopen CiA 402 drives, node IDs 1,2,3``."""
        ids = ",".join(str(n.node_id) for n in self.bank.nodes.values())
        return f"CANopen CiA 402 drives, node IDs {ids}"

    def start_text(self, rate_hz: float) -> str:
        """Nodes, object dictionary and controller rate."""
        return (
            f"{self.nodes_text()}, object dictionary {CIA402_EDS_NAME}, controller {rate_hz:g} Hz"
        )

    def report_rx_overrun(self, t_s: float, count: int) -> None:
        """EMCY 0x8110 (CAN overrun) on every node while frames are dropped."""
        self.bank.report_rx_overrun(t_s, count)


@dataclass(frozen=True)
class Cia402Drive:
    """One robot's CiA 402 drive: its ``[cia402]`` section."""

    params: Cia402Params = Cia402Params()
    description: str = CIA402_EDS_NAME
    channel: str = ""  #: the robot's bus channel (names its nodes' state files)

    def own_ids(self) -> frozenset[int]:
        """The COB-IDs of its node IDs."""
        return frozenset(b + n for n in self.params.node_ids for b in _NODE_BASES)

    def frame_decoder(self) -> None:
        """CANopen frames are recorded raw (not misread by a DBC)."""
        return None

    def sync_period_s(self, firmware: FirmwareParams) -> float:
        """The EDS default cycle period 0x1006 (a master may write another)."""
        return EDS_CYCLE_S

    def build(
        self, view: DriveView, firmware: FirmwareParams, controller: ControllerParams
    ) -> Cia402Unit:
        """The three drives on ``view``, their object dictionaries from the EDS."""
        from omnid.protocol.files import cia402_eds_text

        bank = Cia402Bank(
            self.params, view, firmware, controller, cia402_eds_text(), channel=self.channel
        )
        return Cia402Unit(bank)


class Cia402Profile:
    """Reads ``[cia402]`` (node IDs and the drive's options)."""

    name = "cia402"

    def configure(self, config: Config) -> Cia402Drive:
        """The drive of this robot's ``[cia402]`` section."""
        return Cia402Drive(config.build(Cia402Params), channel=str(config.value("bus.channel")))

    def kicker(self, config: Config) -> AuxiliaryNodes | None:
        """The robot's kicker board on a field: a CANopen slave of its own node-ID."""
        from omnid.nodes.kicker import KickerBoardParams
        from omnid.nodes.kicker_canopen import KickerCanopenConfig
        from omnid.physics.world_params import KickerParams
        from omnid.protocol.files import kicker_eds_text

        firmware = config.build(KickerBoardParams)
        if not firmware.on_bus:
            return None
        physics = config.build(KickerParams)
        return KickerCanopenConfig(firmware.canopen_node_id, kicker_eds_text(), physics, firmware)


PROFILE = Cia402Profile()
