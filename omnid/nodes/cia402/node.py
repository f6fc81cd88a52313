"""One emulated CANopen CiA 402 drive: NMT, heartbeat, SDO, PDO, SYNC, EMCY and the drive.

Frames in and out are ``(cob_id, data)`` pairs; :class:`~omnid.nodes.cia402.bank.Cia402Bank`
routes them and wraps them in :class:`~omnid.protocol.CanFrame`. Time is simulation time.
"""

from __future__ import annotations

from collections.abc import Callable

from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emergency import EmcyProducer, Errors
from omnid.nodes.cia402.objects import wire_objects
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.cia402.pdo import PdoEngine, Rpdo
from omnid.nodes.cia402.sdo_server import SdoServer
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.drive_view import DriveView
from omnid.nodes.units import RADPS_TO_RPM
from omnid.protocol.canopen.cobid import (
    COB_ID_INVALID,
    HEARTBEAT_BASE,
    SDO_TX_BASE,
    NmtCommand,
    NmtState,
)
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.canopen.emcy import EmcyCode

Out = list[tuple[int, bytes]]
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
#: producer heartbeat time (CiA 301), ms; 0: no heartbeat
HEARTBEAT_TIME = 0x1017
#: fault causes that a fault reset clears by itself (nothing live keeps them)
_COMM_FAULTS = (EmcyCode.HEARTBEAT, EmcyCode.RPDO_TIMEOUT, EmcyCode.FOLLOWING_ERROR)


class Cia402Node:
    """Node ``node_id`` driving wheel ``wheel`` (0..2) of the robot behind ``view``."""

    def __init__(
        self,
        node_id: int,
        wheel: int,
        od: ObjectDictionary,
        view: DriveView,
        params: Cia402Params,
        max_rpm: float,
        emit: EventSink,
    ) -> None:
        self.node_id = node_id
        self.wheel = wheel
        self.number = wheel + 1
        self.view = view
        self.params = params
        self._emit = emit
        self.store = ObjectStore(od)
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
        }
        self._heartbeat_next_s = float("inf")
        self._consumer_last_s: float | None = None
        self._consumer_lost = False
        self._limited_since: float | None = None
        self._overrun_last_s: float | None = None  #: time of the last reported CAN overrun
        self.pending: Out = []  #: frames produced outside handle/on_tick (EMCY of writes)
        self.pdo.install_hooks()
        wire_objects(self)
        self.drive.position.on_following_error = lambda: self._fault(
            EmcyCode.FOLLOWING_ERROR, "following error"
        )
        self.store.on_write(HEARTBEAT_TIME, 0, self._heartbeat_time_written)

    # events ------------------------------------------------------------------------------
    def _drive_state(self, old: DriveState, new: DriveState, why: str) -> None:
        self._emit(self.now_s, self.number, "state", f"{old.value} -> {new.value} ({why})")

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
        self._consumer_last_s, self._consumer_lost = None, False
        self.nmt = NmtState.PRE_OPERATIONAL
        self._restart_heartbeat(t_s)
        self.bump_comm()
        self._emit(t_s, self.number, "state", "nmt boot-up -> pre-operational")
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
        new = NMT_NEXT[cmd]
        if new is not self.nmt:
            self._emit(
                t_s, self.number, "state", f"nmt {self.nmt.name.lower()} -> {new.name.lower()}"
            )
            self.nmt = new
        if new is NmtState.STOPPED:
            self.drive.disable("nmt stopped")
        return []

    # heartbeat --------------------------------------------------------------------------
    def heartbeat_period_s(self) -> float:
        """Producer heartbeat time 0x1017, s (0: no heartbeat)."""
        return self.store.get_int(HEARTBEAT_TIME) * 1e-3

    def _restart_heartbeat(self, t_s: float) -> None:
        """The next heartbeat one period after ``t_s`` (none while 0x1017 is 0)."""
        period_s = self.heartbeat_period_s()
        self._heartbeat_next_s = t_s + period_s if period_s else float("inf")

    def _heartbeat_time_written(self, value: Value) -> None:
        """An accepted write of 0x1017: takes effect now (the period restarts)."""
        self.store.put(HEARTBEAT_TIME, 0, value)
        self._restart_heartbeat(self.now_s)

    # input -------------------------------------------------------------------------------
    def on_sdo(self, data: bytes, t_s: float) -> Out:
        """An SDO request (ignored in stopped)."""
        if self.nmt is NmtState.STOPPED:
            return []
        self.now_s = t_s
        answers = self.sdo.handle(data, t_s)
        return [(self.sdo_tx, answer) for answer in answers] + self.take_pending()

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

    def on_heartbeat(self, t_s: float) -> None:
        """The consumed producer's heartbeat arrived."""
        self._consumer_last_s = t_s
        self._consumer_lost = False

    def on_rx_overrun(self, t_s: float) -> None:
        """Received frames were lost: EMCY 0x8110 once, cleared after a quiet period."""
        self.now_s = t_s
        self._overrun_last_s = t_s
        self._error(EmcyCode.CAN_OVERRUN, "CAN overrun: received frames lost")

    def consumer(self) -> tuple[int, float]:
        """(producer node ID, timeout s) of 0x1016 sub1; time 0 = off."""
        value = self.store.get_int(0x1016, 1)
        return value >> 16 & 0x7F, (value & 0xFFFF) * 1e-3

    # periodic ----------------------------------------------------------------------------
    def on_tick(self, t_s: float, dt_s: float) -> Out:
        """Once per controller period: drive, supervision, heartbeat, event PDOs, timeouts."""
        self.now_s = t_s
        out = self.take_pending()
        self._supervise(t_s)
        self._overrun_gone(t_s)
        self.drive.tick(t_s, dt_s)
        if t_s >= self._heartbeat_next_s - 1e-9:
            out.append((HEARTBEAT_BASE + self.node_id, bytes([self.nmt])))
            period_s = self.heartbeat_period_s()
            self._heartbeat_next_s += period_s
            if self._heartbeat_next_s <= t_s:
                self._heartbeat_next_s = t_s + period_s
        abort = self.sdo.check_timeout(t_s)
        if abort is not None:
            out.append((self.sdo_tx, abort))
        if self.nmt is NmtState.OPERATIONAL:
            for rpdo in self.pdo.timed_out_rpdos(t_s):
                self._fault(EmcyCode.RPDO_TIMEOUT, f"RPDO{rpdo.number} timeout")
            if self.pdo.tpdos:
                out += self.pdo.on_tick(t_s)
        out += self.take_pending()
        return out

    def _supervise(self, t_s: float) -> None:
        view, w = self.view, self.wheel
        if view.temperature_c(w) >= view.temperature_limit_c():
            self._fault(EmcyCode.OVER_TEMPERATURE, "winding over-temperature")
        if view.encoder_stuck(w):
            self._fault(EmcyCode.ENCODER, "encoder fault")
        if self.controller_fault:
            self._fault(EmcyCode.INTERNAL_SOFTWARE, "controller fault")
        producer, timeout_s = self.consumer()
        last = self._consumer_last_s
        lost = timeout_s > 0 and last is not None and t_s - last > timeout_s + 1e-9
        if lost and not self._consumer_lost:
            self._consumer_lost = True
            self._fault(EmcyCode.HEARTBEAT, f"heartbeat of node {producer} lost")
        if view.current_limited(w) and self.drive.powered:
            if self._limited_since is None:
                self._limited_since = t_s
            elif t_s - self._limited_since >= self.params.current_limit_emcy_s:
                self._error(EmcyCode.CURRENT_LIMIT, "current limit active")
        else:
            self._limited_since = None
            self._clear(EmcyCode.CURRENT_LIMIT)

    def _overrun_gone(self, t_s: float) -> None:
        """Clear EMCY 0x8110 once no frame was lost for ``cia402.can_overrun_clear_s``."""
        last_s = self._overrun_last_s
        if last_s is not None and t_s - last_s >= self.params.can_overrun_clear_s - 1e-9:
            self._overrun_last_s = None
            self._clear(EmcyCode.CAN_OVERRUN)

    # errors ------------------------------------------------------------------------------
    def _emcy_cob(self) -> int | None:
        cob = self.store.get_int(0x1014)
        if cob & COB_ID_INVALID or self.nmt is NmtState.STOPPED:
            return None
        return cob & 0x7FF

    def _error(self, code: EmcyCode, cause: str) -> None:
        data = self.errors.raise_(code, cause)
        if data is None:
            return
        self._emit(self.now_s, self.number, "flag", f"EMCY 0x{int(code):04X} {cause}")
        self._send_emcy(data)

    def _clear(self, code: EmcyCode) -> None:
        data = self.errors.clear(code)
        if data is None:
            return
        self._emit(self.now_s, self.number, "clear", f"EMCY 0x{int(code):04X} cleared")
        self._send_emcy(data)

    def _emcy_inhibit_s(self) -> float:
        """0x1015, in 100 us."""
        return self.store.get_int(0x1015) * 1e-4

    def _send_emcy(self, data: bytes) -> None:
        """Queue an EMCY; it leaves with the node's next output the inhibit time 0x1015 allows."""
        if self._emcy_cob() is not None:
            self.emcy.offer(data)

    def _release_emcy(self, t_s: float) -> None:
        """EMCYs whose time has come (dropped if EMCY went off while they waited)."""
        if not self.emcy.waiting:
            return
        cob = self._emcy_cob()
        for ready in self.emcy.release(t_s, self._emcy_inhibit_s()):
            if cob is not None:
                self.pending.append((cob, ready))

    def _fault(self, code: EmcyCode, cause: str) -> None:
        if code in self.errors.active:
            return
        self._error(code, cause)
        self._emit(self.now_s, self.number, "fault", cause)
        self.drive.fault(cause)

    def fault_cleared(self) -> bool:
        """Fault reset: clear the errors whose cause is gone; True when none is left."""
        view, w = self.view, self.wheel
        live = {
            EmcyCode.OVER_TEMPERATURE: view.temperature_c(w) >= view.temperature_limit_c(),
            EmcyCode.ENCODER: view.encoder_stuck(w),
            EmcyCode.INTERNAL_SOFTWARE: self.controller_fault,
        }
        for code in (*_COMM_FAULTS, *live):
            if not live.get(code, False):
                self._clear(code)
        return not any(live.values())

    def take_pending(self) -> Out:
        """Frames queued by writes and errors since the last call (EMCYs as 0x1015 allows)."""
        self._release_emcy(self.now_s)
        out, self.pending = self.pending, []
        return out

    # telemetry ---------------------------------------------------------------------------
    def velocity_rpm(self) -> int:
        """0x606C: measured motor speed, rpm."""
        return round(self.view.measured_motor_radps(self.wheel) * RADPS_TO_RPM)
