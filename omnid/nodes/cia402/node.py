"""One emulated CANopen CiA 402 drive: NMT, SDO, PDO, SYNC, supervision and the drive.

Frames in and out are ``(cob_id, data)`` pairs; :class:`~omnid.nodes.cia402.bank.Cia402Bank`
routes them and wraps them in :class:`~omnid.protocol.CanFrame`. Time is simulation time.
Its helpers: :mod:`~.guarding` (heartbeat, guarding, communication errors), :mod:`~.emcy_link`
(errors, EMCY), :mod:`~.comm_faults` (the injected fault catalogue), :mod:`~.node_id_store` (LSS
node-ID, state file), :mod:`~.time_consumer` (TIME).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from omnid.nodes.bank_base import FaultKind
from omnid.nodes.cia402.comm_faults import CommFaults
from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emcy_link import EmcyLink
from omnid.nodes.cia402.emergency import EmcyProducer, Errors
from omnid.nodes.cia402.frame_pairs import Out
from omnid.nodes.cia402.guarding import Guarding
from omnid.nodes.cia402.lss_slave import LssSlave
from omnid.nodes.cia402.node_id_store import NodeIdStore
from omnid.nodes.cia402.objects import wire_objects
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.cia402.pdo import PdoEngine, Rpdo
from omnid.nodes.cia402.sdo_server import SdoServer
from omnid.nodes.cia402.state_file import StateFile
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.cia402.time_consumer import consume_time, time_cob_id, wire_time
from omnid.nodes.cia402.torque import rated_torque_mnm
from omnid.nodes.drive_view import DriveView
from omnid.nodes.units import RADPS_TO_RPM
from omnid.protocol.canopen.cobid import HEARTBEAT_BASE, SDO_TX_BASE, NmtCommand, NmtState
from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.canopen.emcy import EmcyCode

#: (t_s, wheel number, kind, detail) -> None
EventSink = Callable[[float, int, str, str], None]

#: NMT command -> state after it (resets pass through initialisation and boot-up)
NMT_NEXT: dict[NmtCommand, NmtState] = {
    NmtCommand.START: NmtState.OPERATIONAL,
    NmtCommand.STOP: NmtState.STOPPED,
    NmtCommand.PRE_OPERATIONAL: NmtState.PRE_OPERATIONAL,
    NmtCommand.RESET_NODE: NmtState.PRE_OPERATIONAL,
    NmtCommand.RESET_COMMUNICATION: NmtState.PRE_OPERATIONAL,
}


class Cia402Node:
    """Node ``node_id`` driving wheel ``wheel`` (0..2) of the robot behind ``view``."""

    def __init__(
        self,
        node_id: int,
        wheel: int,
        od_for: Callable[[int], ObjectDictionary],
        view: DriveView,
        params: Cia402Params,
        max_rpm: float,
        emit: EventSink,
        state_file: StateFile | None = None,
    ) -> None:
        self.configured_id = node_id  #: the node-ID of the configuration (its LSS serial)
        self.wheel = wheel
        self.number = wheel + 1
        self.view = view
        self.params = params
        self._emit = emit
        self.state_file = state_file or StateFile(None)
        saved, stored_id = self.state_file.load()
        self.stored_id = stored_id  #: the node-ID LSS stored (None: the configured one)
        self.node_id = stored_id or node_id
        self.store = ObjectStore(od_for(self.node_id))
        self.store.saved = saved
        home = od_for(node_id)
        identity = tuple(int(home.entries[0x1018 << 8 | s].default) for s in (1, 2, 3, 4))
        self.id_store = NodeIdStore(self, od_for)
        self.lss = LssSlave(identity, self.node_id, self.id_store.store_node_id)  # type: ignore[arg-type]
        #: counters of this node's CANopen services (the bank adds them up)
        self.counts: Counter[str] = Counter()
        self.sdo = SdoServer(self.store, params.sdo_timeout_s, params.sdo_block_size)
        self.pdo = PdoEngine(self.store)
        self.errors = Errors()
        self.emcy = EmcyProducer()
        self.drive = Drive(view, wheel, max_rpm, self._drive_state)
        self.nmt = NmtState.BOOTUP
        self.now_s = 0.0
        self.controller_fault = False
        self.comm_version = 0  #: bumped when a COB-ID or the heartbeat consumer changes
        self.boot_values = {
            (0x2000, 1): view.gain(wheel, "kp"),
            (0x2000, 2): view.gain(wheel, "ki"),
            (0x2000, 3): view.gain(wheel, "kd"),
            (0x2001, 0): view.current_limit_a(wheel),
            (0x6076, 0): rated_torque_mnm(
                view.torque_constant_nm_per_a(wheel), int(home.entries[0x6075 << 8].default)
            ),
        }
        self._limited_since: float | None = None
        self._overrun_last_s: float | None = None  #: time of the last reported CAN overrun
        self.pending: Out = []  #: frames produced outside handle/on_tick (EMCY of writes)
        self.pdo.install_hooks()
        wire_objects(self)
        self.emcy_link = EmcyLink(self)
        self.guarding = Guarding(self)
        self.comm_faults = CommFaults(self)
        #: injected faults of the CANopen catalogue -> their parameter
        self.faults: dict[FaultKind, float] = self.comm_faults.active
        self.drive.position.on_following_error = lambda: self.emcy_link.fault(
            EmcyCode.FOLLOWING_ERROR, "following error"
        )
        wire_time(self.store, self.bump_comm)
        for sub, value in enumerate(identity, 1):  # the LSS address stays the power-on one
            self.store.on_read(0x1018, sub, lambda value=value: value)  # type: ignore[misc]

    # events ------------------------------------------------------------------------------
    def event(self, kind: str, detail: str) -> None:
        """An event of this node at its current time."""
        self._emit(self.now_s, self.number, kind, detail)

    def _drive_state(self, old: DriveState, new: DriveState, why: str) -> None:
        self.event("state", f"{old.value} -> {new.value} ({why})")

    def bump_comm(self) -> None:
        """A routing-relevant object changed (the bank re-routes)."""
        self.comm_version += 1

    # NMT ---------------------------------------------------------------------------------
    @property
    def sdo_tx(self) -> int:
        """COB-ID of the SDO answers."""
        return SDO_TX_BASE + self.node_id

    def boot(self, t_s: float) -> Out:
        """Power-on: initialise everything, send boot-up, enter pre-operational."""
        self.now_s = t_s
        return self._reset(t_s, application=True)

    def _reset(self, t_s: float, application: bool) -> Out:
        st = self.store
        self.id_store.take_pending()
        st.reset(0x1000, 0x1FFF)
        if application:
            st.reset(0x2000, 0x9FFF)
            for (index, sub), value in self.boot_values.items():
                st.put(index, sub, st.saved.get(index << 8 | sub, value))
            self.drive.boot()
        self.apply_application()
        self.errors.active.pop(EmcyCode.HEARTBEAT, None)
        self.emcy.reset()
        self.sdo.reset()
        self.pdo.rebuild()
        self.comm_faults.reset()
        self.nmt = NmtState.PRE_OPERATIONAL
        self.guarding.reset(t_s)
        self.bump_comm()
        self.event("state", "nmt boot-up -> pre-operational")
        return [(HEARTBEAT_BASE + self.node_id, bytes([NmtState.BOOTUP]))]

    def apply_application(self) -> None:
        """Hand the stored drive parameters to the drive and the physics (after a reset)."""
        st = self.store
        for k, writer in st.writers.items():
            if k >> 8 >= 0x2000 and k >> 8 != 0x6040:
                writer(st.values[k])

    def nmt_command(self, command: int, t_s: float) -> Out:
        """An NMT command addressed to this node (or to all)."""
        self.now_s = t_s
        try:
            cmd = NmtCommand(command)
        except ValueError:
            return []
        if cmd is NmtCommand.RESET_NODE:
            return self._reset(t_s, application=True)
        if cmd is NmtCommand.RESET_COMMUNICATION:
            return self._reset(t_s, application=False)
        self.set_nmt(NMT_NEXT[cmd], "")
        return []

    def set_nmt(self, new: NmtState, why: str) -> None:
        """Enter NMT state ``new`` (an event when it changes; stopped disables the drive)."""
        if new is not self.nmt:
            change = f"nmt {self.nmt.name.lower()} -> {new.name.lower()}"
            self.event("state", f"{change} ({why})" if why else change)
            self.nmt = new
        if new is NmtState.STOPPED:
            self.drive.disable("nmt stopped")

    # LSS and the state file -----------------------------------------------------------------
    def on_lss(self, data: bytes, t_s: float) -> tuple[bytes | None, str]:
        """A frame on 0x7E5: the answer's data for 0x7E4 (or None) and the outcome counted."""
        self.now_s = t_s
        return self.id_store.on_lss(data)

    def persist(self) -> None:
        """0x1010 save / 0x1011 load: the saved values into the state file (if configured)."""
        self.id_store.persist()

    # heartbeat and guarding ------------------------------------------------------------------
    def heartbeat_period_s(self) -> float:
        """Producer heartbeat time 0x1017, s (0: no heartbeat)."""
        return self.guarding.heartbeat_period_s()

    def life_time_s(self) -> float:
        """Guard time 0x100C x life time factor 0x100D, s (0: life guarding off)."""
        return self.guarding.life_time_s()

    def on_guard_rtr(self, t_s: float) -> Out:
        """A remote frame on 0x700 + node-ID: the toggle bit and the NMT state."""
        self.now_s = t_s
        return self.guarding.on_guard_rtr(t_s)

    def on_heartbeat(self, t_s: float) -> None:
        """The consumed producer's heartbeat arrived (a lost one resolves its error)."""
        self.now_s = t_s
        self.guarding.on_heartbeat(t_s)

    def consumer(self) -> tuple[int, float]:
        """(producer node ID, timeout s) of 0x1016 sub1; time 0 = off."""
        return self.guarding.consumer()

    # TIME and EMCY consumer ---------------------------------------------------------------
    def time_cob_id(self) -> int | None:
        """COB-ID of TIME when this node consumes it (0x1012 bit 31), else None."""
        return time_cob_id(self.store)

    def on_time(self, data: bytes, t_s: float) -> bool:
        """A TIME message: kept in 0x2100 (False: not 6 bytes, or in stopped)."""
        return self.nmt is not NmtState.STOPPED and consume_time(self.store, data)

    def emcy_consumed(self) -> list[int]:
        """The COB-IDs of the valid entries of the EMCY consumer object 0x1028."""
        return self.emcy_link.consumed()

    def on_emcy(self, cob_id: int, data: bytes, t_s: float) -> bool:
        """A consumed EMCY: recorded in 0x2101, an event, the reaction of 0x2101 sub 4."""
        return self.emcy_link.on_emcy(cob_id, data, t_s)

    # input -------------------------------------------------------------------------------
    def on_sdo(self, data: bytes, t_s: float) -> Out:
        """An SDO request (ignored in stopped); the SDO faults of the catalogue act here."""
        if self.nmt is NmtState.STOPPED:
            return []
        self.now_s = t_s
        return self.comm_faults.on_sdo(data, t_s)

    def on_remote(self, cob_id: int, t_s: float) -> Out | None:
        """An RTR on a TPDO's COB-ID (operational only); None when none allows it (CiA 301)."""
        if self.nmt is not NmtState.OPERATIONAL:
            return None
        self.now_s = t_s
        answer = self.pdo.remote_request(cob_id, t_s)
        return None if answer is None else [answer]

    def on_rpdo(self, rpdo: Rpdo, data: bytes, t_s: float) -> tuple[Out, bool]:
        """An RPDO (only in operational); returns (frames, accepted)."""
        if self.nmt is not NmtState.OPERATIONAL:
            return [], False
        self.now_s = t_s
        ok = self.pdo.receive(rpdo, data, t_s)
        return self.take_pending(), ok

    def on_sync(self, counter: int | None, t_s: float) -> Out:
        """SYNC: synchronous RPDOs take effect, CSV takes its target, synchronous TPDOs go."""
        if self.nmt is not NmtState.OPERATIONAL:
            return []
        self.now_s = t_s
        self.pdo.apply_buffered()
        self.drive.on_sync()
        return self.take_pending() + self.pdo.on_sync(counter, t_s)

    def on_rx_overrun(self, t_s: float) -> None:
        """Received frames were lost: EMCY 0x8110 once, cleared after a quiet period."""
        self.now_s = t_s
        self._overrun_last_s = t_s
        self.emcy_link.error(EmcyCode.CAN_OVERRUN, "CAN overrun: received frames lost")

    # periodic ----------------------------------------------------------------------------
    def on_tick(self, t_s: float, dt_s: float) -> Out:
        """Once per controller period: drive, supervision, heartbeat, event PDOs, timeouts."""
        self.now_s = t_s
        out = self.take_pending()
        self._supervise(t_s)
        self._overrun_gone(t_s)
        self.drive.tick(t_s, dt_s)
        out += self.comm_faults.due(t_s)
        if self.guarding.beat_due(t_s):
            out += self.comm_faults.heartbeat((HEARTBEAT_BASE + self.node_id, bytes([self.nmt])))
        abort = self.sdo.check_timeout(t_s)
        if abort is not None:
            out.append((self.sdo_tx, abort))
        if self.nmt is NmtState.OPERATIONAL:
            for rpdo in self.pdo.timed_out_rpdos(t_s):
                self.emcy_link.fault(EmcyCode.RPDO_TIMEOUT, f"RPDO{rpdo.number} timeout")
            if self.pdo.tpdos:
                out += self.pdo.on_tick(t_s)
        out += self.take_pending()
        return out

    def _supervise(self, t_s: float) -> None:
        view, w, link = self.view, self.wheel, self.emcy_link
        if view.temperature_c(w) >= view.temperature_limit_c():
            link.fault(EmcyCode.OVER_TEMPERATURE, "winding over-temperature")
        if view.encoder_stuck(w):
            link.fault(EmcyCode.ENCODER, "encoder fault")
        if self.controller_fault:
            link.fault(EmcyCode.INTERNAL_SOFTWARE, "controller fault")
        self.guarding.supervise(t_s)
        if view.current_limited(w) and self.drive.powered:
            if self._limited_since is None:
                self._limited_since = t_s
            elif t_s - self._limited_since >= self.params.current_limit_emcy_s:
                link.error(EmcyCode.CURRENT_LIMIT, "current limit active")
        else:
            self._limited_since = None
            link.clear(EmcyCode.CURRENT_LIMIT)

    def _overrun_gone(self, t_s: float) -> None:
        """Clear EMCY 0x8110 once no frame was lost for ``cia402.can_overrun_clear_s``."""
        last_s = self._overrun_last_s
        if last_s is not None and t_s - last_s >= self.params.can_overrun_clear_s - 1e-9:
            self._overrun_last_s = None
            self.emcy_link.clear(EmcyCode.CAN_OVERRUN)

    # errors and the fault catalogue ---------------------------------------------------------
    def fault_cleared(self) -> bool:
        """Fault reset: clear the errors whose cause is gone; True when none is left."""
        return self.emcy_link.fault_cleared()

    def take_pending(self) -> Out:
        """Frames queued by writes and errors since the last call (EMCYs as 0x1015 allows)."""
        self.emcy_link.release(self.now_s)
        out, self.pending = self.pending, []
        return out

    def set_fault(self, fault: FaultKind, value: float, active: bool) -> None:
        """Inject (``active``) or clear one fault of the catalogue; ``value`` its parameter."""
        if fault is not FaultKind.RESTART:
            self.comm_faults.set(fault, value, active)
        elif active:
            self.counts["fault_restart"] += 1
            self.pending += self._reset(self.now_s, application=True)

    def transmit(self, pairs: Out) -> Out:
        """What of ``pairs`` leaves the node: mute and the PDO faults act here."""
        return self.comm_faults.transmit(pairs)

    # telemetry ---------------------------------------------------------------------------
    def velocity_rpm(self) -> int:
        """0x606C: measured motor speed, rpm."""
        return round(self.view.measured_motor_radps(self.wheel) * RADPS_TO_RPM)
