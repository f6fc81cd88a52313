"""The three CiA 402 drives of one robot behind the daemon's ``(frame, time) -> frames`` seam.

Same interface as :class:`omnid.nodes.NodeBank` (see :class:`omnid.nodes.drive_bank.DriveBank`);
``nodes``, ``states()`` and ``errors()`` are keyed by wheel number 1..3 as there, and each
node's CANopen ID is ``nodes[n].node_id`` (``cia402.node_ids[n - 1]``).
"""

from __future__ import annotations

import enum
import functools
from typing import TYPE_CHECKING

from omnid.nodes.bank_base import BankBase, FaultKind
from omnid.nodes.cia402.frame_pairs import Out
from omnid.nodes.cia402.node import Cia402Node
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.cia402.pdo import Rpdo
from omnid.nodes.cia402.state_file import StateFile, state_path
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
from omnid.protocol.canopen.lss import LSS_MASTER_COB_ID, LSS_SLAVE_COB_ID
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
    LSS = "lss"
    TIME = "time"
    EMCY = "emcy"  #: an EMCY this node consumes (0x1028)
    GUARD = "guard"  #: remote frame on 0x700 + node-ID
    TPDO_RTR = "tpdo_rtr"  #: remote frame on a TPDO's COB-ID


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
#: the parameter of each fault of the CANopen catalogue that takes one, and its default
FAULT_PARAMETER: dict[FaultKind, tuple[str, float]] = {
    FaultKind.SDO_ABORT: ("abort_code", 0x0800_0000),
    FaultKind.SDO_DELAY: ("delay_s", 0.5),
    FaultKind.PDO_LENGTH: ("length", 0),
    FaultKind.EMCY: ("emcy_code", 0x1000),
}
#: active EMCY code -> the Status error flag telemetry shows
ERROR_FLAG: dict[EmcyCode, ErrorFlag] = {
    EmcyCode.CURRENT_LIMIT: ErrorFlag.CURRENT_LIMIT,
    EmcyCode.OVER_TEMPERATURE: ErrorFlag.OVERTEMPERATURE,
    EmcyCode.ENCODER: ErrorFlag.ENCODER_FAULT,
    EmcyCode.RPDO_TIMEOUT: ErrorFlag.COMMAND_TIMEOUT,
    EmcyCode.HEARTBEAT: ErrorFlag.COMMAND_TIMEOUT,
}


@functools.lru_cache(maxsize=32)
def _dictionary(eds_text: str, node_id: int) -> ObjectDictionary:
    """The EDS of one node ID, parsed once: it is read-only, so banks share it (a team's robots
    of one node ID, and omnid identify's replay, which builds a bank per candidate)."""
    return ObjectDictionary.from_eds_text(eds_text, node_id)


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
        channel: str = "",
    ) -> None:
        super().__init__(view, max_events)
        self.params = params
        self.dt_s = 1.0 / float(controller_params.rate_hz)
        max_rpm = firmware_params.max_target_motor_radps * RADPS_TO_RPM
        od_for = functools.partial(_dictionary, eds_text)  # by node ID (LSS may change it)
        for wheel, node_id in enumerate(params.node_ids[:WHEELS]):
            state = StateFile(state_path(params.state_dir, channel, node_id))
            self.nodes[wheel + 1] = Cia402Node(
                node_id, wheel, od_for, view, params, max_rpm, self._log.emit, state
            )
        self.by_id = {n.node_id: n for n in self.nodes.values()}
        self._node_list = tuple(self.nodes.values())
        self._routes: dict[int, list[Target]] = {}
        self._remote: dict[int, list[Target]] = {}  #: remote frames: guarding, TPDO RTRs
        self._emcy_routes: dict[int, list[Target]] = {}  #: consumed EMCY COB-IDs
        self._route_version = -1
        self._feedback_keys: frozenset[tuple[int, bool]] = frozenset()
        self._rx_overrun_count = 0  #: the daemon's last reported count of dropped frames

    # daemon interface ----------------------------------------------------------------------
    @property
    def feedback_keys(self) -> frozenset[tuple[int, bool]]:
        """Frames that mark the daemon's realtime jitter and READY: the heartbeats (on the
        current node-IDs: an LSS-configured ID counts from the reset that takes it)."""
        if self._route_version != self._version():
            self._reroute()
        return self._feedback_keys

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

    def mute_tpdos(self) -> None:
        """Build no TPDO any more (omnid identify's replay reads the same values from the
        state); sending is all a TPDO does, so the drives behave the same."""
        for node in self._node_list:
            node.pdo.muted = True

    # counters and states --------------------------------------------------------------------
    @property
    def counters(self) -> dict[str, int]:
        """Frames by kind, SDO aborts, refused frames by reason, ..."""
        out = super().counters
        out["sdo_aborts"] = sum(n.sdo.aborts for n in self._node_list)
        for node in self._node_list:  # node services, then the drive's refusals and events
            for name, count in (*node.counts.items(), *node.drive.counts.items()):
                out[name] = out.get(name, 0) + count
        emcy_dropped = sum(n.emcy.dropped for n in self._node_list)
        if emcy_dropped:
            out["emcy_dropped"] = emcy_dropped  # more waited for the inhibit time than it keeps
        clamped = sum(n.drive.torque.clamped for n in self._node_list)
        if clamped:
            out["torque_clamped"] = clamped  # target torques written above 0x6072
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
                flags |= ERROR_FLAG.get(code, ErrorFlag(0))  # type: ignore[arg-type]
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
            if self._route_version != self._version():
                self._reroute()
            if self._emcy_routes:
                self._loop_back(pairs)
        return [CanFrame(cob, data) for cob, data in pairs]

    def _loop_back(self, pairs: Out) -> None:
        """EMCYs of one node that a sibling consumes (a node does not receive its own frames
        from the bus); the reactions' frames leave with the next output."""
        for cob, data in pairs:
            for _route, node, _ in self._emcy_routes.get(cob, ()):
                if node.emcy_link.cob() != cob:
                    self._count_emcy(node.on_emcy(cob, data, self.now_s))

    def _count_emcy(self, accepted: bool) -> None:
        self._counts["rx_emcy" if accepted else "emcy_ignored"] += 1

    def boot(self, t_s: float) -> list[CanFrame]:
        """Power-on: each node sends its boot-up message and enters pre-operational."""
        self.now_s = t_s
        out: Out = []
        for node in self._node_list:
            out += node.transmit(node.boot(t_s))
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
            out += node.transmit(node.on_tick(t_s, dt))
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
        if self._route_version != self._version():
            self._reroute()
        if frame.is_remote:
            return self._frames(self._remote_frame(frame.can_id, t_s), "tx_answer")
        targets = self._routes.get(frame.can_id)
        if targets is None:
            counts["foreign"] += 1
            return []
        out: Out = []
        data = frame.data
        for route, node, rpdo in targets:
            if route is _Route.SDO:
                counts["rx_sdo"] += 1
                out += node.transmit(node.on_sdo(data, t_s))
            elif route is _Route.RPDO:
                assert rpdo is not None
                pairs, ok = node.on_rpdo(rpdo, data, t_s)
                counts["rx_rpdo" if ok else "rpdo_ignored"] += 1
                out += node.transmit(pairs)
            elif route is _Route.SYNC:
                if len(data) > 1:
                    counts["rejected_sync_length"] += 1
                    return []
                out += node.transmit(node.on_sync(data[0] if data else None, t_s))
            elif route is _Route.HEARTBEAT:
                node.on_heartbeat(t_s)
                out += node.transmit(node.take_pending())
            elif route is _Route.LSS:
                answer, outcome = node.on_lss(data, t_s)
                counts[f"lss_{outcome}"] += 1
                if answer is not None:
                    out += node.transmit([(LSS_SLAVE_COB_ID, answer)])
            elif route is _Route.TIME:
                ok = node.on_time(data, t_s)
                counts["rx_time" if ok else "time_ignored"] += 1
            elif route is _Route.EMCY:
                self._count_emcy(node.on_emcy(frame.can_id, data, t_s))
                out += node.transmit(node.take_pending())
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
            out += node.transmit(node.nmt_command(command, t_s))
        return out

    def _remote_frame(self, can_id: int, t_s: float) -> Out:
        """A remote frame: a guard RTR or a TPDO's RTR, answered where allowed, else counted."""
        counts = self._counts
        targets = self._remote.get(can_id)
        if targets is None:
            counts["rejected_remote_frame"] += 1
            return []
        out: Out = []
        for route, node, _ in targets:
            if route is _Route.GUARD:
                out += node.transmit(node.on_guard_rtr(t_s))
                continue
            answer = node.on_remote(can_id, t_s)
            if answer is None:
                counts["rtr_ignored"] += 1  # RTR not allowed (COB-ID bit 30) or not operational
            else:
                counts["rx_rtr"] += 1
                out += node.transmit(answer)
        return out

    # the CANopen fault catalogue -------------------------------------------------------------
    def _protocol_fault(
        self, node: int, fault: FaultKind, params: dict[str, float], active: bool
    ) -> None:
        """Inject or clear one fault of the catalogue (see :class:`FaultKind`) on wheel ``node``."""
        target = self.nodes[node]
        name, default = FAULT_PARAMETER.get(fault, ("", 0.0))
        value = float(params.get(name, default)) if name else 0.0
        target.now_s = self.now_s
        target.set_fault(fault, value, active)
        self._counts[f"fault_injected_{fault.value}" if active else "fault_cleared"] += 1
        if active:
            detail = fault.value + (f" {name}={_shown(name, value)}" if name else "")
        else:
            detail = f"{fault.value} cleared"
        self._log.emit(self.now_s, node, "inject", detail)

    def _clear_protocol_faults(self, node: int) -> None:
        target = self.nodes[node]
        for fault in list(target.faults):
            target.set_fault(fault, 0.0, False)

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
        self.by_id = {n.node_id: n for n in self._node_list}
        routes: dict[int, list[Target]] = {NMT_COB_ID: [(_Route.NMT, self._node_list[0], None)]}
        remote: dict[int, list[Target]] = {}
        emcy: dict[int, list[Target]] = {}
        routes[LSS_MASTER_COB_ID] = [(_Route.LSS, n, None) for n in self._node_list]
        for node in self._node_list:
            remote.setdefault(HEARTBEAT_BASE + node.node_id, []).append((_Route.GUARD, node, None))
            for tpdo in node.pdo.tpdos:
                remote.setdefault(tpdo.cob_id, []).append((_Route.TPDO_RTR, node, None))
            time_cob = node.time_cob_id()
            if time_cob is not None:
                routes.setdefault(time_cob, []).append((_Route.TIME, node, None))
            for cob in node.emcy_consumed():
                target = (_Route.EMCY, node, None)
                routes.setdefault(cob, []).append(target)
                emcy.setdefault(cob, []).append(target)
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
        self._routes, self._remote, self._emcy_routes = routes, remote, emcy
        nodes = self._node_list
        self._feedback_keys = frozenset((HEARTBEAT_BASE + n.node_id, False) for n in nodes)
        self._route_version = self._version()


def _shown(name: str, value: float) -> str:
    """A fault parameter as the event shows it (codes in hex)."""
    return f"0x{int(value):X}" if name.endswith("_code") else f"{value:g}"
