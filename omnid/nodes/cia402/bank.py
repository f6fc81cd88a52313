"""The three CiA 402 drives of one robot behind the daemon's ``(frame, time) -> frames`` seam.

Same interface as :class:`omnid.nodes.NodeBank` (see :class:`omnid.nodes.drive_bank.DriveBank`);
``nodes``, ``states()`` and ``errors()`` are keyed by wheel number 1..3 as there, and each
node's CANopen ID is ``nodes[n].node_id`` (``cia402.node_ids[n - 1]``).
"""

from __future__ import annotations

import enum
from typing import TYPE_CHECKING

from omnid.nodes.bank_base import BankBase
from omnid.nodes.cia402.node import Cia402Node, Out
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.cia402.pdo import Rpdo
from omnid.nodes.drive_view import WHEELS, DriveView
from omnid.nodes.units import RADPS_TO_RPM
from omnid.protocol.canopen.cobid import (
    HEARTBEAT_BASE,
    NMT_COB_ID,
    SDO_RX_BASE,
    TPDO_BASES,
    NmtState,
)
from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.canopen.emcy import EmcyCode
from omnid.protocol.frames import CanFrame, ErrorFlag
from omnid.protocol.frames import State as NodeState

if TYPE_CHECKING:
    from omnid.nodes.firmware_params import FirmwareParams
    from omnid.physics.params import ControllerParams


class _Route(enum.Enum):
    NMT = "nmt"
    SYNC = "sync"
    SDO = "sdo"
    RPDO = "rpdo"
    HEARTBEAT = "heartbeat"


Target = tuple[_Route, Cia402Node, Rpdo | None]

#: CiA 402 state -> the daemon's node state (telemetry, events)
NODE_STATE: dict[DriveState, NodeState] = {
    DriveState.NOT_READY_TO_SWITCH_ON: NodeState.BOOT,
    DriveState.SWITCH_ON_DISABLED: NodeState.DISABLED,
    DriveState.READY_TO_SWITCH_ON: NodeState.DISABLED,
    DriveState.SWITCHED_ON: NodeState.DISABLED,
    DriveState.OPERATION_ENABLED: NodeState.ENABLED,
    DriveState.QUICK_STOP_ACTIVE: NodeState.ENABLED,
    DriveState.FAULT_REACTION_ACTIVE: NodeState.FAULT,
    DriveState.FAULT: NodeState.FAULT,
}
#: active EMCY code -> the Status error flag telemetry shows
ERROR_FLAG: dict[EmcyCode, ErrorFlag] = {
    EmcyCode.CURRENT_LIMIT: ErrorFlag.CURRENT_LIMIT,
    EmcyCode.OVER_TEMPERATURE: ErrorFlag.OVERTEMPERATURE,
    EmcyCode.ENCODER: ErrorFlag.ENCODER_FAULT,
    EmcyCode.RPDO_TIMEOUT: ErrorFlag.COMMAND_TIMEOUT,
    EmcyCode.HEARTBEAT: ErrorFlag.COMMAND_TIMEOUT,
}


class Cia402Bank(BankBase[Cia402Node]):
    """CANopen nodes ``params.node_ids`` of one robot; never raises on any frame."""

    numbering = "wheels"

    def __init__(
        self,
        params: Cia402Params,
        view: DriveView,
        firmware_params: FirmwareParams,
        controller_params: ControllerParams,
        eds_text: str,
        *,
        max_events: int = 1024,
    ) -> None:
        super().__init__(view, max_events)
        self.params = params
        self.dt_s = 1.0 / float(controller_params.rate_hz)
        max_rpm = firmware_params.max_target_motor_radps * RADPS_TO_RPM
        for wheel, node_id in enumerate(params.node_ids[:WHEELS]):
            od = ObjectDictionary.from_eds_text(eds_text, node_id)
            self.nodes[wheel + 1] = Cia402Node(
                node_id, wheel, od, view, params, max_rpm, self._log.emit
            )
        self.by_id = {n.node_id: n for n in self.nodes.values()}
        self._node_list = tuple(self.nodes.values())
        self._routes: dict[int, list[Target]] = {}
        self._route_version = -1
        self._rx_overrun_count = 0  #: the daemon's last reported count of dropped frames

    # daemon interface ----------------------------------------------------------------------
    @property
    def feedback_keys(self) -> frozenset[tuple[int, bool]]:
        """Frames that mark the daemon's realtime jitter and READY: the heartbeats."""
        return frozenset((HEARTBEAT_BASE + n.node_id, False) for n in self._node_list)

    @property
    def tpdo1_keys(self) -> frozenset[tuple[int, bool]]:
        """Default TPDO1 keys (benchmarks measure SYNC to TPDO latency on them)."""
        return frozenset((TPDO_BASES[0] + n.node_id, False) for n in self._node_list)

    def heartbeat_period_s(self) -> float:
        """Producer heartbeat period of the first node, s (the EDS default 0.1 s; >= 1 ms)."""
        return max(self._node_list[0].heartbeat_period_s(), 1e-3)

    def sync_cob_id(self) -> int:
        """COB-ID of SYNC (0x1005 of the first node)."""
        return self._node_list[0].store.get_int(0x1005) & 0x7FF

    def is_sync(self, frame: CanFrame) -> bool:
        """Whether ``frame`` is a SYNC (DLC 0, or 1 with the counter)."""
        return (
            frame.can_id == self.sync_cob_id()
            and not (frame.is_extended or frame.is_remote or frame.is_error or frame.is_fd)
            and len(frame.data) <= 1
        )

    def ticks_per_sync(self, rate_hz: float) -> int:
        """Lockstep: controller ticks per SYNC, from the cycle period 0x1006 (us)."""
        period_s = self._node_list[0].store.get_int(0x1006) * 1e-6
        return max(1, round(period_s * rate_hz))

    # counters and states --------------------------------------------------------------------
    @property
    def counters(self) -> dict[str, int]:
        """Frames by kind, SDO aborts, refused frames by reason, ..."""
        out = super().counters
        out["sdo_aborts"] = sum(n.sdo.aborts for n in self._node_list)
        for n in self._node_list:
            for name, count in n.drive.counts.items():  # drive refusals and events
                out[name] = out.get(name, 0) + count
        emcy_dropped = sum(n.emcy.dropped for n in self._node_list)
        if emcy_dropped:
            out["emcy_dropped"] = emcy_dropped  # more waited for the inhibit time than it keeps
        return out

    def states(self) -> dict[int, NodeState]:
        """Each wheel's drive state in the daemon's terms (BOOT before boot-up)."""
        return {
            n: NodeState.BOOT if node.nmt is NmtState.BOOTUP else NODE_STATE[node.drive.state]
            for n, node in self.nodes.items()
        }

    def errors(self) -> dict[int, int]:
        """Status-style error flags of each wheel, from the active errors and live limits."""
        out = {}
        for n, node in self.nodes.items():
            flags = ErrorFlag(0)
            for code in node.errors.active:
                flags |= ERROR_FLAG.get(code, ErrorFlag(0))
            if self.view.current_limited(node.wheel):
                flags |= ErrorFlag.CURRENT_LIMIT
            if self.view.voltage_saturated(node.wheel):
                flags |= ErrorFlag.VOLTAGE_SATURATED
            out[n] = int(flags)
        return out

    def drive_states(self) -> dict[int, DriveState]:
        """CiA 402 state of each wheel's drive."""
        return {n: node.drive.state for n, node in self.nodes.items()}

    # output --------------------------------------------------------------------------------
    def _frames(self, pairs: Out, counter: str) -> list[CanFrame]:
        if pairs:
            self._counts[counter] += len(pairs)
        return [CanFrame(cob, data) for cob, data in pairs]

    def boot(self, t_s: float) -> list[CanFrame]:
        """Power-on: each node sends its boot-up message and enters pre-operational."""
        self.now_s = t_s
        out: Out = []
        for node in self._node_list:
            out += node.boot(t_s)
        self.booted = True
        self._reroute()
        return self._frames(out, "tx_bootup")

    def on_tick(self, t_s: float) -> list[CanFrame]:
        """Drives, supervision, heartbeats, event-driven TPDOs, timeouts due at ``t_s``."""
        if not self.booted:
            return []
        self.now_s = t_s
        out: Out = []
        dt = self.dt_s
        for node in self._node_list:
            out += node.on_tick(t_s, dt)
        return self._frames(out, "tx_tick")

    # input ---------------------------------------------------------------------------------
    def handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        """Process one received frame; returns the frames to send in answer."""
        counts = self._counts
        counts["rx"] += 1
        if not self.booted:
            counts["rx_before_boot"] += 1
            return []
        self.now_s = t_s
        try:
            return self._handle(frame, t_s)
        except Exception:  # never let one frame stop the daemon; counted for the logs
            counts["handler_errors"] += 1
            return []

    def _handle(self, frame: CanFrame, t_s: float) -> list[CanFrame]:
        counts = self._counts
        if frame.is_error:
            counts["rejected_error_frame"] += 1
            return []
        if frame.is_fd:
            counts["fd_ignored"] += 1
            return []
        if frame.is_extended:
            counts["rejected_extended_id"] += 1
            return []
        if frame.is_remote:
            counts["rejected_remote_frame"] += 1
            return []
        if self._route_version != self._version():
            self._reroute()
        targets = self._routes.get(frame.can_id)
        if targets is None:
            counts["foreign"] += 1
            return []
        out: Out = []
        data = frame.data
        for route, node, rpdo in targets:
            if route is _Route.SDO:
                counts["rx_sdo"] += 1
                out += node.on_sdo(data, t_s)
            elif route is _Route.RPDO:
                assert rpdo is not None
                pairs, ok = node.on_rpdo(rpdo, data, t_s)
                counts["rx_rpdo" if ok else "rpdo_ignored"] += 1
                out += pairs
            elif route is _Route.SYNC:
                if len(data) > 1:
                    counts["rejected_sync_length"] += 1
                    return []
                out += node.on_sync(data[0] if data else None, t_s)
            elif route is _Route.HEARTBEAT:
                node.on_heartbeat(t_s)
            else:
                out += self._nmt(data, t_s)
                break
        if targets[0][0] is _Route.SYNC:
            counts["rx_sync"] += 1
        return self._frames(out, "tx_answer")

    def _nmt(self, data: bytes, t_s: float) -> Out:
        counts = self._counts
        if len(data) != 2:
            counts["rejected_nmt_length"] += 1
            return []
        command, target = data[0], data[1]
        if target == 0:
            nodes = list(self._node_list)
        elif target in self.by_id:
            nodes = [self.by_id[target]]
        else:
            counts["nmt_other_node"] += 1
            return []
        counts["rx_nmt"] += 1
        out: Out = []
        for node in nodes:
            out += node.nmt_command(command, t_s)
        return out

    def report_rx_overrun(self, t_s: float, count: int) -> None:
        """The daemon's running count of received frames it dropped; a rise is a CAN overrun.

        Every node raises EMCY 0x8110 (register bit 4, communication) and records it in 0x1003;
        it clears (EMCY 0x0000) on the node's tick once ``cia402.can_overrun_clear_s`` passes
        without a further rise. The frames leave with the next ``on_tick`` or ``handle``.
        """
        last, self._rx_overrun_count = self._rx_overrun_count, count
        if count <= last or not self.booted:
            return
        self.now_s = t_s
        self._counts["rx_overruns"] += 1
        for node in self._node_list:
            node.on_rx_overrun(t_s)

    # routing ---------------------------------------------------------------------------------
    def _version(self) -> int:
        return sum(n.comm_version + n.pdo.version for n in self._node_list)

    def _reroute(self) -> None:
        """COB-ID -> targets, from every node's current communication objects."""
        routes: dict[int, list[Target]] = {NMT_COB_ID: [(_Route.NMT, self._node_list[0], None)]}
        for node in self._node_list:
            sync = node.store.get_int(0x1005) & 0x7FF
            routes.setdefault(sync, []).append((_Route.SYNC, node, None))
            routes.setdefault(SDO_RX_BASE + node.node_id, []).append((_Route.SDO, node, None))
            for rpdo in node.pdo.rpdos:
                routes.setdefault(rpdo.cob_id, []).append((_Route.RPDO, node, rpdo))
            producer, timeout_s = node.consumer()
            if timeout_s > 0 and producer:
                routes.setdefault(HEARTBEAT_BASE + producer, []).append(
                    (_Route.HEARTBEAT, node, None)
                )
        self._routes = routes
        self._route_version = self._version()
