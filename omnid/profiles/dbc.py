"""The ``dbc`` profile: three controllers speaking a DBC (the shipped ``omnid.dbc`` or a
user's own, with its role mapping and ``protocol.id_offset``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes import NodeBank
from omnid.protocol import CanFrame, Feedback, FrameKind, Protocol, Sync
from omnid.protocol.files import DEFAULT_DBC_NAME

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.nodes import DriveView, FirmwareParams
    from omnid.physics.params import ControllerParams
    from omnid.profiles.base import AuxiliaryNodes, FrameKey


def ticks_per_period(period_s: float, rate_hz: float) -> int:
    """Whole controller ticks in one ``period_s`` (lockstep advance per Sync), at least 1.

    Raises ValueError when the period is not a whole number of ticks (to 1e-6 relative).
    """
    exact = period_s * rate_hz
    n = max(1, round(exact))
    if abs(exact - n) > 1e-6 * max(1.0, exact):
        raise ValueError(
            f"feedback period {period_s:g} s is not a whole number of controller ticks "
            f"at {rate_hz:g} Hz ({exact:g})"
        )
    return n


def _key(frame: CanFrame) -> FrameKey:
    return frame.can_id, frame.is_extended


class DbcUnit:
    """The built drive: a :class:`~omnid.nodes.NodeBank` and the frames the daemon watches."""

    answers_sync_at_once = False

    def __init__(
        self, drive: DbcDrive, bank: NodeBank, firmware: FirmwareParams, rate_hz: float
    ) -> None:
        proto = drive.protocol
        self.bank = bank
        self._drive = drive
        self._firmware = firmware
        self.feedback_keys = (
            frozenset(_key(proto.encode(Feedback(n, 0, 0.0, 0.0))) for n in bank.nodes)
            if proto.supports(FrameKind.FEEDBACK)
            else frozenset()
        )
        self._sync_key = _key(proto.encode(Sync(None))) if proto.supports(FrameKind.SYNC) else None
        self.jitter_period_s = float(firmware.feedback_period_s)
        self._ticks_per_sync = ticks_per_period(firmware.feedback_period_s, rate_hz)

    @property
    def has_sync(self) -> bool:
        """Whether the protocol maps a Sync frame."""
        return self._sync_key is not None

    def is_sync(self, frame: CanFrame) -> bool:
        """Whether ``frame`` is this robot's Sync."""
        return _key(frame) == self._sync_key and isinstance(
            self._drive.protocol.decode(frame), Sync
        )

    def ticks_per_sync(self, rate_hz: float) -> int:
        """One feedback period of controller ticks."""
        return self._ticks_per_sync

    def nodes_text(self) -> str:
        """``nodes 1,2,3``."""
        return "nodes " + ",".join(str(n) for n in sorted(self.bank.states()))

    def start_text(self, rate_hz: float) -> str:
        """``nodes 1,2,3, protocol omnid.dbc, controller 1000 Hz, feedback 1 ms, ...``."""
        fw = self._firmware
        return (
            f"{self.nodes_text()}, protocol {self._drive.description}, controller {rate_hz:g} Hz, "
            f"feedback {fw.feedback_period_s * 1e3:g} ms, status {fw.status_period_s * 1e3:g} ms, "
            f"heartbeat {fw.heartbeat_period_s * 1e3:g} ms"
        )

    def report_rx_overrun(self, t_s: float, count: int) -> None:
        """The DBC firmware has no overrun report (the daemon counts the drops)."""


@dataclass(frozen=True)
class DbcDrive:
    """One robot's DBC drive: its compiled protocol and the DBC's name for the start line."""

    protocol: Protocol
    description: str = DEFAULT_DBC_NAME

    def own_ids(self) -> frozenset[int]:
        """Every ID of its protocol (``protocol.id_offset`` moves them all, Sync and CommandAll
        included)."""
        return frozenset(e.frame_id for e in self.protocol.entries)

    def frame_decoder(self) -> Protocol:
        """Its own protocol."""
        return self.protocol

    def sync_period_s(self, firmware: FirmwareParams) -> float:
        """A Sync advances one feedback period."""
        return float(firmware.feedback_period_s)

    def build(
        self, view: DriveView, firmware: FirmwareParams, controller: ControllerParams
    ) -> DbcUnit:
        """The three nodes on ``view``."""
        bank = NodeBank(self.protocol, view, firmware, controller)
        return DbcUnit(self, bank, firmware, float(controller.rate_hz))


class DbcProfile:
    """Reads ``[protocol]`` (the DBC, its roles and ID offset)."""

    name = "dbc"

    def configure(self, config: Config) -> DbcDrive:
        """The drive of this robot's ``[protocol]`` section."""
        from omnid.protocol import ProtocolParams, load_protocol

        params = config.build(ProtocolParams)
        return DbcDrive(load_protocol(params), params.dbc or DEFAULT_DBC_NAME)

    def kicker(self, config: Config) -> AuxiliaryNodes | None:
        """The robot's kicker board on a field: its DBC's kicker frames (None without them)."""
        from omnid.nodes.kicker import KickerBoardParams, kicker_board
        from omnid.physics.world_params import KickerParams
        from omnid.protocol import ProtocolParams
        from omnid.protocol.files import load_kicker_protocol

        return kicker_board(
            load_kicker_protocol(config.build(ProtocolParams)),
            config.build(KickerParams),
            config.build(KickerBoardParams),
        )


PROFILE = DbcProfile()
