"""The kicker board as a CANopen (CiA 301) slave, for robots whose bus is CANopen (docs/field.md).

Its own node-ID (``kicker.canopen_node_id``) and EDS (``omnid/protocol/kicker.eds``): NMT with
boot-up and heartbeat (0x1017), an SDO server, four RPDOs and four TPDOs over the object
store (the CiA 402 drives' engine). The command is object 0x2000 (RPDO1 maps it): writing its
counter (sub 4) issues it, so an RPDO, or SDO writes of subs 1-3 then 4, kick; the status is
0x2001 (TPDO1, event timer 10 ms), read live from the firmware. The firmware itself (charger,
counters, flags, timeout) is the DBC board's (:class:`~omnid.nodes.kicker.KickerBoard`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omnid.nodes.cia402.pdo import PdoEngine
from omnid.nodes.cia402.sdo_server import SdoServer
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.event_log import EventLog, FirmwareEvent
from omnid.nodes.kicker import KICKER_NODE as _NODE
from omnid.nodes.kicker import KickerBoard, KickerBoardParams, KickerError
from omnid.protocol import CanFrame
from omnid.protocol.canopen.cobid import (
    HEARTBEAT_BASE,
    NMT_COB_ID,
    RPDO_BASES,
    SDO_RX_BASE,
    SDO_TX_BASE,
    SYNC_COB_ID,
    NmtCommand,
    NmtState,
    parse_nmt,
)
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.frames import Kick

if TYPE_CHECKING:
    from omnid.nodes.drive_view import DriveView
    from omnid.physics.params import ControllerParams
    from omnid.physics.world_params import KickerParams

COMMAND, STATUS, CLEAR = 0x2000, 0x2001, 0x2002


class KickerCanopen:
    """The built CANopen board: a :class:`~omnid.nodes.drive_bank.NodeGroup`."""

    def __init__(
        self,
        node_id: int,
        eds_text: str,
        view: DriveView,
        physics: KickerParams,
        firmware: KickerBoardParams,
    ) -> None:
        self.node_id = node_id
        self.eds_text = eds_text
        self.core = KickerBoard(None, view, physics, firmware, counter_modulus=256)
        self.nmt = NmtState.BOOTUP
        self._counts: Counter[str] = Counter()
        self._log = EventLog(self._counts)
        self._next_heartbeat_s = 0.0
        self._reset_communication()

    def _reset_communication(self) -> None:
        """Fresh object store, SDO server and PDO tables from the EDS (NMT reset, boot)."""
        self.store = ObjectStore(ObjectDictionary.from_eds_text(self.eds_text, self.node_id))
        self.sdo = SdoServer(self.store, timeout_s=1.0)
        self.pdo = PdoEngine(self.store)
        self.pdo.install_hooks()
        self.pdo.rebuild()
        core = self.core
        status = core.status
        self.store.on_read(STATUS, 1, lambda: round(status().voltage_v * 100.0))
        self.store.on_read(
            STATUS,
            2,
            lambda: (s := status()).charging | s.ready << 1 | s.ball_detected << 2,
        )
        self.store.on_read(STATUS, 3, lambda: core.kicks % 256)
        self.store.on_read(STATUS, 4, lambda: int(core.errors))
        self.store.on_read(STATUS, 5, lambda: status().last_counter % 256)
        self.store.on_read(0x1001, 0, lambda: 1 if core.errors else 0)
        self.store.on_write(COMMAND, 4, self._on_counter)
        self.store.on_write(CLEAR, 0, self._on_clear)
        self._t_s = 0.0

    # --- NodeGroup
    @property
    def counters(self) -> dict[str, int]:
        """The board's counters: frames, SDO aborts, rejected frames, kicks, flags."""
        return {**self._counts, **self.core.counters, "sdo_aborts": self.sdo.aborts}

    def boot(self, t_s: float) -> list[CanFrame]:
        """Power on: the boot-up message, then pre-operational with heartbeats."""
        self.core.start(t_s)
        self._t_s = t_s
        self.nmt = NmtState.PRE_OPERATIONAL
        self._next_heartbeat_s = t_s + self._heartbeat_s()
        return [CanFrame(HEARTBEAT_BASE + self.node_id, bytes([NmtState.BOOTUP]))]

    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        """NMT, SYNC, SDO requests and RPDOs; other frames are ignored (another node's)."""
        self._t_s = t_s
        if frame.is_extended or frame.is_remote or frame.is_error or frame.is_fd:
            return []
        cob, data = frame.can_id, bytes(frame.data)
        if cob == NMT_COB_ID:
            return self._nmt(data, t_s)
        if self.nmt is NmtState.STOPPED:
            return []
        if cob == SDO_RX_BASE + self.node_id:
            self._counts["sdo_requests"] += 1
            return [CanFrame(SDO_TX_BASE + self.node_id, r) for r in self.sdo.handle(data, t_s)]
        if self.nmt is not NmtState.OPERATIONAL:
            return []
        if cob == SYNC_COB_ID:
            self.pdo.apply_buffered()
            return self._frames(self.pdo.on_sync(data[0] if data else None, t_s))
        for rpdo in self.pdo.rpdos:
            if rpdo.cob_id == cob:
                if not self.pdo.receive(rpdo, data, t_s):
                    self._counts["rejected_rpdo_length"] += 1
                    self.core._flag(
                        KickerError.BAD_FRAME, t_s, f"RPDO{rpdo.number} of {len(data)} bytes"
                    )
                return []
        return []

    def on_tick(self, t_s: float) -> list[CanFrame]:
        """Charge; event-driven TPDOs in operational; heartbeats."""
        self._t_s = t_s
        self.core.advance(t_s)
        out: list[CanFrame] = []
        if self.nmt is NmtState.OPERATIONAL:
            out += self._frames(self.pdo.on_tick(t_s))
        period = self._heartbeat_s()
        if period > 0 and t_s + 1e-9 >= self._next_heartbeat_s:
            self._next_heartbeat_s = max(self._next_heartbeat_s + period, t_s)
            out.append(CanFrame(HEARTBEAT_BASE + self.node_id, bytes([self.nmt])))
        return out

    def has_events(self) -> bool:
        return self._log.has_events() or self.core.has_events()

    def drain_events(self) -> list[FirmwareEvent]:
        return self._log.drain() + self.core.drain_events()

    # --- the board
    def _heartbeat_s(self) -> float:
        return self.store.get_int(0x1017, 0) * 1e-3

    def _on_counter(self, value: object) -> None:
        counter = int(value)  # type: ignore[call-overload]
        self.store.put(COMMAND, 4, counter)
        get = self.store.get_int
        kick = Kick(get(COMMAND, 1) * 0.01, get(COMMAND, 2), get(COMMAND, 3), 0, counter)
        self.core.command(kick, self._t_s)

    def _on_clear(self, value: object) -> None:
        if int(value):  # type: ignore[call-overload]
            self.core.command(Kick(0.0, 0, int(self.core.charge), 1, None), self._t_s)
        self.store.put(CLEAR, 0, 0)

    def _nmt(self, data: bytes, t_s: float) -> list[CanFrame]:
        parsed = parse_nmt(data)
        if parsed is None:
            self._counts["rejected_nmt"] += 1
            return []
        command, node = parsed
        if node not in (0, self.node_id):
            return []
        try:
            cmd = NmtCommand(command)
        except ValueError:
            self._counts["rejected_nmt"] += 1
            return []
        old = self.nmt
        if cmd in (NmtCommand.RESET_NODE, NmtCommand.RESET_COMMUNICATION):
            self._reset_communication()
            self._t_s = t_s
            self.nmt = NmtState.PRE_OPERATIONAL
            self._next_heartbeat_s = t_s + self._heartbeat_s()
            self._log.emit(t_s, _NODE, "state", f"kicker NMT {cmd.name.lower()}")
            return [CanFrame(HEARTBEAT_BASE + self.node_id, bytes([NmtState.BOOTUP]))]
        self.nmt = {
            NmtCommand.START: NmtState.OPERATIONAL,
            NmtCommand.STOP: NmtState.STOPPED,
            NmtCommand.PRE_OPERATIONAL: NmtState.PRE_OPERATIONAL,
        }[cmd]
        if self.nmt is not old:
            self._log.emit(t_s, _NODE, "state", f"kicker NMT {self.nmt.name.lower()}")
        return []

    def _frames(self, pairs: list[tuple[int, bytes]]) -> list[CanFrame]:
        return [CanFrame(cob, data) for cob, data in pairs]


@dataclass(frozen=True)
class KickerCanopenConfig:
    """The configured CANopen board: an :class:`~omnid.profiles.base.AuxiliaryNodes`."""

    node_id: int
    eds_text: str
    physics: KickerParams
    firmware: KickerBoardParams
    name: str = "kicker"

    def own_ids(self) -> frozenset[int]:
        """Its SDO request ID and the four RPDO IDs of its node-ID."""
        return frozenset({SDO_RX_BASE + self.node_id, *(b + self.node_id for b in RPDO_BASES)})

    def build(self, view: DriveView, controller: ControllerParams) -> KickerCanopen:
        return KickerCanopen(self.node_id, self.eds_text, view, self.physics, self.firmware)
