"""Heartbeat and node / life guarding of one node (CiA 301), and what a lost master does.

The producer heartbeat 0x1017 (ms) is scheduled here. Node guarding answers a guard RTR on
0x700 + node-ID while 0x1017 is 0 (the two are exclusive; the heartbeat wins). The master is
watched by the consumer heartbeat 0x1016 sub 1 and, once a guard RTR arrived, by life guarding
(guard time 0x100C x life time factor 0x100D). A loss is a communication error: its EMCY, then
the NMT state of the error behaviour 0x1029 sub 1, then the drive reaction of the abort
connection option code 0x6007 (CiA 402).
"""

from __future__ import annotations

from collections import Counter
from typing import Protocol

from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emcy_link import EmcyLink
from omnid.nodes.cia402.emergency import Errors
from omnid.nodes.cia402.frame_pairs import Out
from omnid.nodes.cia402.store import ObjectStore
from omnid.protocol.canopen.cobid import HEARTBEAT_BASE, NmtState, guard_answer
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.ds402 import DriveState
from omnid.protocol.canopen.emcy import EmcyCode

#: producer heartbeat time (CiA 301), ms; 0: no heartbeat
HEARTBEAT_TIME = 0x1017
CONSUMER_HEARTBEAT = 0x1016  #: sub 1: producer node-ID (bits 16..22), timeout ms (bits 0..15)
GUARD_TIME, LIFE_TIME_FACTOR = 0x100C, 0x100D  #: ms; life time = guard time x factor
ERROR_BEHAVIOUR = 0x1029  #: sub 1: communication error
ABORT_CONNECTION = 0x6007  #: CiA 402 abort connection option code
#: 0x1029 sub 1 values (CiA 301): what a communication error does to the NMT state
COMM_ERROR_PRE_OPERATIONAL, COMM_ERROR_NO_CHANGE, COMM_ERROR_STOPPED = 0, 1, 2


class GuardedNode(Protocol):
    """What guarding reads and calls of a node (a :class:`~.node.Cia402Node`)."""

    store: ObjectStore
    errors: Errors
    emcy_link: EmcyLink
    drive: Drive
    counts: Counter[str]
    node_id: int
    nmt: NmtState
    now_s: float

    def set_nmt(self, new: NmtState, why: str) -> None: ...
    def event(self, kind: str, detail: str) -> None: ...
    def take_pending(self) -> Out: ...


class Guarding:
    """The heartbeat schedule of ``node``, its guarding, and its watch on the master."""

    def __init__(self, node: GuardedNode) -> None:
        self.node = node
        self._next_beat_s = float("inf")
        self._consumer_last_s: float | None = None
        self._consumer_lost = False
        self._toggle = 0
        self._guard_last_s: float | None = None  #: last guard RTR (life guarding armed)
        self._life_lost = False
        node.store.on_write(HEARTBEAT_TIME, 0, self._heartbeat_time_written)

    def reset(self, t_s: float) -> None:
        """NMT reset: the watches disarmed, the toggle 0, the heartbeat one period after."""
        self._consumer_last_s, self._consumer_lost = None, False
        self._toggle, self._guard_last_s, self._life_lost = 0, None, False
        self._restart_heartbeat(t_s)

    # producer heartbeat --------------------------------------------------------------------
    def heartbeat_period_s(self) -> float:
        """Producer heartbeat time 0x1017, s (0: no heartbeat)."""
        return self.node.store.get_int(HEARTBEAT_TIME) * 1e-3

    def _restart_heartbeat(self, t_s: float) -> None:
        """The next heartbeat one period after ``t_s`` (none while 0x1017 is 0)."""
        period_s = self.heartbeat_period_s()
        self._next_beat_s = t_s + period_s if period_s else float("inf")

    def _heartbeat_time_written(self, value: Value) -> None:
        """An accepted write of 0x1017: takes effect now (the period restarts)."""
        self.node.store.put(HEARTBEAT_TIME, 0, value)
        self._restart_heartbeat(self.node.now_s)
        if value:  # heartbeat and guarding are exclusive (CiA 301): the heartbeat wins
            self._guard_last_s = None

    def beat_due(self, t_s: float) -> bool:
        """Whether a heartbeat is due at ``t_s``; if so the schedule moves on a period."""
        if t_s < self._next_beat_s - 1e-9:
            return False
        period_s = self.heartbeat_period_s()
        self._next_beat_s += period_s
        if self._next_beat_s <= t_s:
            self._next_beat_s = t_s + period_s
        return True

    # the master's heartbeat ----------------------------------------------------------------
    def consumer(self) -> tuple[int, float]:
        """(producer node ID, timeout s) of 0x1016 sub1; time 0 = off."""
        value = self.node.store.get_int(CONSUMER_HEARTBEAT, 1)
        return value >> 16 & 0x7F, (value & 0xFFFF) * 1e-3

    def on_heartbeat(self, t_s: float) -> None:
        """The consumed producer's heartbeat arrived (a lost one resolves its error)."""
        self._consumer_last_s = t_s
        if self._consumer_lost:
            self._consumer_lost = False
            self._comm_resolved(EmcyCode.HEARTBEAT, "heartbeat resumed")

    def supervise(self, t_s: float) -> None:
        """A communication error when the consumer heartbeat or the guard RTRs stay away."""
        producer, timeout_s = self.consumer()
        last = self._consumer_last_s
        lost = timeout_s > 0 and last is not None and t_s - last > timeout_s + 1e-9
        if lost and not self._consumer_lost:
            self._consumer_lost = True
            self._comm_error(EmcyCode.HEARTBEAT, f"heartbeat of node {producer} lost")
        self._life_guard(t_s)

    # node guarding and life guarding ---------------------------------------------------------
    def life_time_s(self) -> float:
        """Guard time 0x100C x life time factor 0x100D, s (0: life guarding off)."""
        st = self.node.store
        return st.get_int(GUARD_TIME) * st.get_int(LIFE_TIME_FACTOR) * 1e-3

    def on_guard_rtr(self, t_s: float) -> Out:
        """A remote frame on 0x700 + node-ID: the toggle bit and the NMT state."""
        node, counts = self.node, self.node.counts
        if self.heartbeat_period_s() > 0:
            counts["guard_ignored_heartbeat"] += 1  # heartbeat producer on: no guarding
            return []
        data = guard_answer(node.nmt, self._toggle)
        self._toggle ^= 1
        if self.life_time_s() > 0:
            counts["rx_guard"] += 1
            self._guard_last_s = t_s
            if self._life_lost:
                self._life_lost = False
                self._comm_resolved(EmcyCode.HEARTBEAT, "life guarding resumed")
        else:
            counts["guard_without_life_time"] += 1  # answered; no life guarding
        return [(HEARTBEAT_BASE + node.node_id, data), *node.take_pending()]

    def _life_guard(self, t_s: float) -> None:
        last, life_s = self._guard_last_s, self.life_time_s()
        if last is None or life_s <= 0 or self._life_lost or t_s - last <= life_s + 1e-9:
            return
        self._life_lost = True
        self.node.counts["life_guard_events"] += 1
        self._comm_error(EmcyCode.HEARTBEAT, f"life guarding: no guard RTR for {life_s:g} s")

    # communication errors ---------------------------------------------------------------------
    def _comm_error(self, code: EmcyCode, cause: str) -> None:
        """A communication error: EMCY, then 0x1029 sub 1 (NMT), then 0x6007 (the drive)."""
        node = self.node
        if code in node.errors.active:
            return
        node.emcy_link.error(code, cause)
        behaviour = node.store.get_int(ERROR_BEHAVIOUR, 1)
        if behaviour == COMM_ERROR_PRE_OPERATIONAL and node.nmt is NmtState.OPERATIONAL:
            node.set_nmt(NmtState.PRE_OPERATIONAL, "error behaviour 0x1029")
        elif behaviour == COMM_ERROR_STOPPED:
            node.emcy_link.release(node.now_s)  # the EMCY leaves before stopped silences it
            node.set_nmt(NmtState.STOPPED, "error behaviour 0x1029")
        option = node.store.get_int(ABORT_CONNECTION)
        if option == 1:  # fault signal
            node.event("fault", cause)
            node.drive.fault(cause)
        elif option == 2:  # disable voltage
            node.drive.disable(cause)
        elif option == 3:  # quick stop
            node.drive.quick_stop(cause)

    def _comm_resolved(self, code: EmcyCode, why: str) -> None:
        """The communication error ``code`` is gone: reset it unless the drive faulted on it."""
        node = self.node
        if node.drive.state not in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE):
            node.emcy_link.clear(code)
            node.event("state", why)
