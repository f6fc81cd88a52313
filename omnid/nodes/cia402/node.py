"""One emulated CANopen CiA 402 drive: NMT, heartbeat, SDO, PDO, SYNC, EMCY and the drive.

Frames in and out are ``(cob_id, data)`` pairs; :class:`~omnid.nodes.cia402.bank.Cia402Bank`
routes them and wraps them in :class:`~omnid.protocol.CanFrame`. Time is simulation time.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from omnid.nodes.bank_base import FaultKind
from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emergency import EmcyProducer, Errors
from omnid.nodes.cia402.lss_slave import LssSlave
from omnid.nodes.cia402.objects import wire_objects
from omnid.nodes.cia402.params import Cia402Params
from omnid.nodes.cia402.pdo import PdoEngine, Rpdo
from omnid.nodes.cia402.sdo_server import SdoServer
from omnid.nodes.cia402.state_file import StateFile
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.cia402.torque import rated_torque_mnm
from omnid.nodes.drive_view import DriveView
from omnid.nodes.units import RADPS_TO_RPM
from omnid.protocol.canopen import sdo as sdo_frames
from omnid.protocol.canopen.cobid import (
    COB_ID_INVALID,
    HEARTBEAT_BASE,
    SDO_TX_BASE,
    NmtCommand,
    NmtState,
    guard_answer,
)
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.canopen.emcy import EmcyCode
from omnid.protocol.canopen.lss import ConfigError
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode
from omnid.protocol.canopen.time_of_day import TIME_CONSUMER, TimeOfDay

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
GUARD_TIME, LIFE_TIME_FACTOR = 0x100C, 0x100D  #: ms; life time = guard time x factor
TIME_COB_ID = 0x1012
EMCY_CONSUMER = 0x1028
ERROR_BEHAVIOUR = 0x1029  #: sub 1: communication error
ABORT_CONNECTION = 0x6007  #: CiA 402 abort connection option code
TIME_RECEIVED = 0x2100  #: manufacturer: the last TIME_OF_DAY consumed (sub 1 ms, sub 2 days)
EMCY_RECEIVED = 0x2101  #: manufacturer: the last EMCY consumed; sub 4 the reaction to it
#: fault causes that a fault reset clears by itself (nothing live keeps them)
_COMM_FAULTS = (EmcyCode.HEARTBEAT, EmcyCode.RPDO_TIMEOUT, EmcyCode.FOLLOWING_ERROR)
#: 0x1029 sub 1 values (CiA 301): what a communication error does to the NMT state
COMM_ERROR_PRE_OPERATIONAL, COMM_ERROR_NO_CHANGE, COMM_ERROR_STOPPED = 0, 1, 2
#: 0x2101 sub 4: what a consumed EMCY (other than an error reset) does to this drive
EMCY_REACTION_RECORD, EMCY_REACTION_QUICK_STOP, EMCY_REACTION_FAULT = 0, 1, 2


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
        self._od_for = od_for
        self.state_file = state_file or StateFile(None)
        saved, stored_id = self.state_file.load()
        self.stored_id = stored_id  #: the node-ID LSS stored (None: the configured one)
        self.node_id = stored_id or node_id
        self.store = ObjectStore(od_for(self.node_id))
        self.store.saved = saved
        home = od_for(node_id)
        identity = tuple(int(home.entries[0x1018 << 8 | s].default) for s in (1, 2, 3, 4))
        self.lss = LssSlave(identity, self.node_id, self._store_node_id)  # type: ignore[arg-type]
        #: counters of this node's CANopen services (the bank adds them up)
        self.counts: Counter[str] = Counter()
        #: injected faults of the CANopen catalogue -> their parameter
        self.faults: dict[FaultKind, float] = {}
        self._frozen: dict[int, bytes] = {}  #: pdo_freeze: COB-ID -> the stale data
        self._delayed: list[tuple[float, int, bytes]] = []  #: sdo_delay: (due, COB-ID, data)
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
        self._heartbeat_next_s = float("inf")
        self._consumer_last_s: float | None = None
        self._consumer_lost = False
        self._guard_toggle = 0
        self._guard_last_s: float | None = None  #: last guard RTR (life guarding armed)
        self._life_lost = False
        self._limited_since: float | None = None
        self._overrun_last_s: float | None = None  #: time of the last reported CAN overrun
        self.pending: Out = []  #: frames produced outside handle/on_tick (EMCY of writes)
        self.pdo.install_hooks()
        wire_objects(self)
        self.drive.position.on_following_error = lambda: self._fault(
            EmcyCode.FOLLOWING_ERROR, "following error"
        )
        self.store.on_write(HEARTBEAT_TIME, 0, self._heartbeat_time_written)
        self.store.on_write(TIME_COB_ID, 0, self._time_cob_written)
        for sub in range(1, 5):
            self.store.on_write(EMCY_CONSUMER, sub, self._emcy_cob_written)
        for sub, value in enumerate(identity, 1):  # the LSS address stays the power-on one
            self.store.on_read(0x1018, sub, lambda value=value: value)  # type: ignore[misc]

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
        self._take_pending_node_id(t_s)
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
        self._guard_toggle, self._guard_last_s, self._life_lost = 0, None, False
        self._delayed.clear()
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
        self._set_nmt(NMT_NEXT[cmd], "")
        return []

    def _set_nmt(self, new: NmtState, why: str) -> None:
        if new is not self.nmt:
            change = f"nmt {self.nmt.name.lower()} -> {new.name.lower()}"
            self._emit(self.now_s, self.number, "state", f"{change} ({why})" if why else change)
            self.nmt = new
        if new is NmtState.STOPPED:
            self.drive.disable("nmt stopped")

    # LSS (CiA 305) ------------------------------------------------------------------------
    def on_lss(self, data: bytes, t_s: float) -> tuple[bytes | None, str]:
        """A frame on 0x7E5: the answer's data for 0x7E4 (or None) and the outcome counted."""
        self.now_s = t_s
        answer, outcome = self.lss.handle(data)
        if outcome in ("node_id_configured", "stored"):
            self._emit(t_s, self.number, "lss", f"{outcome}: node-ID {self.lss.pending_id}")
        return answer, outcome

    def _store_node_id(self, node_id: int) -> int:
        """LSS store configuration: the pending node-ID into the state file."""
        try:
            self.state_file.write(self.store.saved, node_id)
        except OSError as exc:
            self._emit(self.now_s, self.number, "lss", f"store configuration failed: {exc}")
            return ConfigError.STORAGE_ACCESS
        self.stored_id = node_id
        return ConfigError.SUCCESS

    def persist(self) -> None:
        """0x1010 save / 0x1011 load: the saved values into the state file (if configured)."""
        try:
            self.state_file.write(self.store.saved, self.stored_id)
        except OSError as exc:
            self._emit(self.now_s, self.number, "param", f"state file not written: {exc}")
            raise SdoAbort(SdoAbortCode.CANNOT_STORE) from exc

    def _take_pending_node_id(self, t_s: float) -> None:
        """Reset communication: the node-ID LSS configured takes effect (CiA 305)."""
        new = self.lss.pending_id
        if new == self.node_id:
            return
        old_od = self.store.od
        new_od = self._od_for(new)
        saved = self.store.saved
        for k in list(saved):  # saved COB-IDs that were the old defaults follow the node-ID
            entry = old_od.entries.get(k)
            if entry is not None and k >> 8 < 0x2000 and saved[k] == entry.default:
                del saved[k]
        self.store.od = new_od
        self._emit(t_s, self.number, "lss", f"node-ID {self.node_id} -> {new}")
        self.node_id = self.lss.active_id = new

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
        if value:  # heartbeat and guarding are exclusive (CiA 301): the heartbeat wins
            self._guard_last_s = None

    # node guarding and life guarding (CiA 301) ------------------------------------------
    def life_time_s(self) -> float:
        """Guard time 0x100C x life time factor 0x100D, s (0: life guarding off)."""
        return self.store.get_int(GUARD_TIME) * self.store.get_int(LIFE_TIME_FACTOR) * 1e-3

    def on_guard_rtr(self, t_s: float) -> Out:
        """A remote frame on 0x700 + node-ID: the toggle bit and the NMT state."""
        self.now_s = t_s
        if self.heartbeat_period_s() > 0:
            self.counts["guard_ignored_heartbeat"] += 1  # heartbeat producer on: no guarding
            return []
        data = guard_answer(self.nmt, self._guard_toggle)
        self._guard_toggle ^= 1
        if self.life_time_s() > 0:
            self.counts["rx_guard"] += 1
            self._guard_last_s = t_s
            if self._life_lost:
                self._life_lost = False
                self._comm_resolved(EmcyCode.HEARTBEAT, "life guarding resumed")
        else:
            self.counts["guard_without_life_time"] += 1  # answered; no life guarding
        return [(HEARTBEAT_BASE + self.node_id, data), *self.take_pending()]

    def _life_guard(self, t_s: float) -> None:
        last, life_s = self._guard_last_s, self.life_time_s()
        if last is None or life_s <= 0 or self._life_lost or t_s - last <= life_s + 1e-9:
            return
        self._life_lost = True
        self.counts["life_guard_events"] += 1
        self._comm_error(EmcyCode.HEARTBEAT, f"life guarding: no guard RTR for {life_s:g} s")

    # TIME and EMCY consumer ---------------------------------------------------------------
    def time_cob_id(self) -> int | None:
        """COB-ID of TIME when this node consumes it (0x1012 bit 31), else None."""
        value = self.store.get_int(TIME_COB_ID)
        return value & 0x7FF if value & TIME_CONSUMER else None

    def _time_cob_written(self, value: Value) -> None:
        _reject_29_bit(int(value))
        self.store.put(TIME_COB_ID, 0, value)
        self.bump_comm()

    def on_time(self, data: bytes, t_s: float) -> bool:
        """A TIME message: kept in 0x2100 (False: not 6 bytes, or in stopped)."""
        if self.nmt is NmtState.STOPPED:
            return False
        value = TimeOfDay.unpack(data)
        if value is None:
            return False
        self.store.put(TIME_RECEIVED, 1, value.ms)
        self.store.put(TIME_RECEIVED, 2, value.days)
        return True

    def emcy_consumed(self) -> list[int]:
        """The COB-IDs of the valid entries of the EMCY consumer object 0x1028."""
        out = []
        for sub in range(1, self.store.get_int(EMCY_CONSUMER, 0) + 1):
            value = self.store.get_int(EMCY_CONSUMER, sub)
            if not value & COB_ID_INVALID:
                out.append(value & 0x7FF)
        return out

    def _emcy_cob_written(self, value: Value) -> None:
        _reject_29_bit(int(value))
        self.bump_comm()

    def on_emcy(self, cob_id: int, data: bytes, t_s: float) -> bool:
        """A consumed EMCY: recorded in 0x2101, an event, the reaction of 0x2101 sub 4."""
        if self.nmt is NmtState.STOPPED or len(data) != 8:
            return False
        self.now_s = t_s
        code, register = int.from_bytes(data[0:2], "little"), data[2]
        st = self.store
        st.put(EMCY_RECEIVED, 1, cob_id)
        st.put(EMCY_RECEIVED, 2, code)
        st.put(EMCY_RECEIVED, 3, register)
        what = f"EMCY 0x{code:04X} (register 0x{register:02X}) on 0x{cob_id:03X}"
        self._emit(t_s, self.number, "emcy", f"consumed {what}")
        reaction = st.get_int(EMCY_RECEIVED, 4)
        if code == EmcyCode.NO_ERROR:
            return True
        if reaction == EMCY_REACTION_QUICK_STOP:
            self.drive.quick_stop(f"consumed {what}")
        elif reaction == EMCY_REACTION_FAULT:
            self._emit(t_s, self.number, "fault", f"consumed {what}")
            self.drive.fault(f"consumed {what}")
        return True

    # input -------------------------------------------------------------------------------
    def on_sdo(self, data: bytes, t_s: float) -> Out:
        """An SDO request (ignored in stopped); the SDO faults of the catalogue act here."""
        if self.nmt is NmtState.STOPPED:
            return []
        self.now_s = t_s
        faults = self.faults
        if FaultKind.SDO_ABORT in faults:
            self.counts["fault_sdo_abort"] += 1
            self.sdo.reset()
            index = int.from_bytes(data[1:3], "little") if len(data) >= 3 else 0
            sub = data[3] if len(data) >= 4 else 0
            code = int(faults[FaultKind.SDO_ABORT])
            return [(self.sdo_tx, sdo_frames.abort(index, sub, code))]
        answers = self.sdo.handle(data, t_s)
        if FaultKind.SDO_TOGGLE in faults:
            answers = [self._bad_toggle(a) for a in answers]
        if FaultKind.SDO_DROP in faults and answers:
            self.counts["fault_sdo_drop"] += len(answers)
            answers = []
        if FaultKind.SDO_DELAY in faults and answers:
            self.counts["fault_sdo_delay"] += len(answers)
            due = t_s + faults[FaultKind.SDO_DELAY]
            self._delayed += [(due, self.sdo_tx, a) for a in answers]
            answers = []
        return [(self.sdo_tx, answer) for answer in answers] + self.take_pending()

    def _bad_toggle(self, answer: bytes) -> bytes:
        """A segment answer (server command 0 or 1) with its toggle bit (bit 4) flipped."""
        if answer[0] >> 5 not in (0, 1):
            return answer
        self.counts["fault_sdo_toggle"] += 1
        return bytes([answer[0] ^ 0x10]) + answer[1:]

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

    def on_heartbeat(self, t_s: float) -> None:
        """The consumed producer's heartbeat arrived (a lost one resolves its error)."""
        self.now_s = t_s
        self._consumer_last_s = t_s
        if self._consumer_lost:
            self._consumer_lost = False
            self._comm_resolved(EmcyCode.HEARTBEAT, "heartbeat resumed")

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
        if self._delayed:
            out += self._due_answers(t_s)
        if t_s >= self._heartbeat_next_s - 1e-9:
            if FaultKind.HEARTBEAT_STOP in self.faults:
                self.counts["fault_heartbeat_stop"] += 1
            else:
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

    def _due_answers(self, t_s: float) -> Out:
        due = [(cob, data) for when, cob, data in self._delayed if when <= t_s + 1e-9]
        self._delayed = [d for d in self._delayed if d[0] > t_s + 1e-9]
        return due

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
            self._comm_error(EmcyCode.HEARTBEAT, f"heartbeat of node {producer} lost")
        self._life_guard(t_s)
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

    def _comm_error(self, code: EmcyCode, cause: str) -> None:
        """A communication error: EMCY, then 0x1029 sub 1 (NMT), then 0x6007 (the drive)."""
        if code in self.errors.active:
            return
        self._error(code, cause)
        behaviour = self.store.get_int(ERROR_BEHAVIOUR, 1)
        if behaviour == COMM_ERROR_PRE_OPERATIONAL and self.nmt is NmtState.OPERATIONAL:
            self._set_nmt(NmtState.PRE_OPERATIONAL, "error behaviour 0x1029")
        elif behaviour == COMM_ERROR_STOPPED:
            self._release_emcy(self.now_s)  # the EMCY leaves before stopped silences it
            self._set_nmt(NmtState.STOPPED, "error behaviour 0x1029")
        option = self.store.get_int(ABORT_CONNECTION)
        if option == 1:  # fault signal
            self._emit(self.now_s, self.number, "fault", cause)
            self.drive.fault(cause)
        elif option == 2:  # disable voltage
            self.drive.disable(cause)
        elif option == 3:  # quick stop
            self.drive.quick_stop(cause)

    def _comm_resolved(self, code: EmcyCode, why: str) -> None:
        """The communication error ``code`` is gone: reset it unless the drive faulted on it."""
        if self.drive.state not in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
            self._clear(code)
            self._emit(self.now_s, self.number, "state", why)

    def _error(self, code: EmcyCode | int, cause: str) -> None:
        data = self.errors.raise_(code, cause)
        if data is None:
            return
        self._emit(self.now_s, self.number, "flag", f"EMCY 0x{int(code):04X} {cause}")
        self._send_emcy(data)

    def _clear(self, code: EmcyCode | int) -> None:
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

    # the CANopen fault catalogue ---------------------------------------------------------------
    def set_fault(self, fault: FaultKind, value: float, active: bool) -> None:
        """Inject (``active``) or clear one fault of the catalogue; ``value`` its parameter."""
        if fault is FaultKind.RESTART:
            if active:
                self.counts["fault_restart"] += 1
                self.pending += self._reset(self.now_s, application=True)
            return
        if fault is FaultKind.EMCY:
            code = int(value) if active else int(self.faults.get(fault, 0))
            if active:
                self.faults.pop(fault, None)
                if code in self.errors.active:
                    self._clear(code)
                self._error(code, f"injected EMCY 0x{code:04X}")
                self.faults[fault] = code
            elif fault in self.faults:
                self.faults.pop(fault)
                self._clear(code)
            return
        if not active:
            self.faults.pop(fault, None)
            if fault is FaultKind.PDO_FREEZE:
                self._frozen.clear()
            if fault is FaultKind.SDO_DELAY:
                self.pending += [(cob, data) for _, cob, data in self._delayed]
                self._delayed.clear()
            return
        self.faults[fault] = value
        if fault is FaultKind.PDO_FREEZE:
            self._frozen = {p.cob_id: p.last_data for p in self.pdo.tpdos if p.last_data}

    def transmit(self, pairs: Out) -> Out:
        """What of ``pairs`` leaves the node: mute and the PDO faults act here."""
        faults = self.faults
        if not faults or not pairs:
            return pairs
        if FaultKind.MUTE in faults:
            self.counts["fault_mute"] += len(pairs)
            return []
        if not faults.keys() & _PDO_FAULTS:
            return pairs
        tpdo_ids = {p.cob_id for p in self.pdo.tpdos}
        out: Out = []
        for cob, data in pairs:
            if cob not in tpdo_ids:
                out.append((cob, data))
            elif FaultKind.PDO_DROPOUT in faults:
                self.counts["fault_pdo_dropout"] += 1
            else:
                if FaultKind.PDO_FREEZE in faults:
                    self.counts["fault_pdo_freeze"] += 1
                    data = self._frozen.setdefault(cob, data)
                if FaultKind.PDO_LENGTH in faults:
                    self.counts["fault_pdo_length"] += 1
                    n = int(faults[FaultKind.PDO_LENGTH])
                    data = data[:n].ljust(n, b"\0")
                out.append((cob, data))
        return out

    # telemetry ---------------------------------------------------------------------------
    def velocity_rpm(self) -> int:
        """0x606C: measured motor speed, rpm."""
        return round(self.view.measured_motor_radps(self.wheel) * RADPS_TO_RPM)


_PDO_FAULTS = {FaultKind.PDO_DROPOUT, FaultKind.PDO_FREEZE, FaultKind.PDO_LENGTH}


def _reject_29_bit(value: int) -> None:
    """Abort 0x06090030 for a COB-ID with bit 29 (no 29-bit IDs)."""
    if value & 0x2000_0000:
        raise SdoAbort(SdoAbortCode.VALUE_RANGE)
