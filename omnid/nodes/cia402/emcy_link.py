"""The EMCY side of one node (CiA 301): its errors as EMCYs, and the EMCYs it consumes.

Producer: an error new to :class:`~omnid.nodes.cia402.emergency.Errors` (error register 0x1001,
history 0x1003, error code 0x603F) queues its EMCY for COB-ID 0x1014; the EMCYs go into the
node's ``pending`` frames no closer together than the inhibit time 0x1015, and none while
0x1014 is invalid or the node is stopped. A cleared error sends the "error reset" EMCY.
Consumer: the valid COB-IDs of 0x1028; an EMCY received on one is kept in 0x2101 (subs 1..3)
and the reaction of 0x2101 sub 4 applied to the drive.
"""

from __future__ import annotations

from typing import Protocol

from omnid.nodes.cia402.drive import Drive
from omnid.nodes.cia402.emergency import EmcyProducer, Errors
from omnid.nodes.cia402.frame_pairs import Out
from omnid.nodes.cia402.objects import reject_29_bit
from omnid.nodes.cia402.store import ObjectStore
from omnid.nodes.drive_view import DriveView
from omnid.protocol.canopen.cobid import COB_ID_INVALID, NmtState
from omnid.protocol.canopen.datatypes import Value
from omnid.protocol.canopen.emcy import EmcyCode

EMCY_COB_ID, EMCY_INHIBIT = 0x1014, 0x1015  #: inhibit time in 100 us
EMCY_CONSUMER = 0x1028
EMCY_RECEIVED = 0x2101  #: manufacturer: the last EMCY consumed; sub 4 the reaction to it
#: 0x2101 sub 4: what a consumed EMCY (other than an error reset) does to this drive
EMCY_REACTION_RECORD, EMCY_REACTION_QUICK_STOP, EMCY_REACTION_FAULT = 0, 1, 2
#: fault causes that a fault reset clears by itself (nothing live keeps them)
_COMM_FAULTS = (EmcyCode.HEARTBEAT, EmcyCode.RPDO_TIMEOUT, EmcyCode.FOLLOWING_ERROR)


class EmcyNode(Protocol):
    """What the EMCY link reads and calls of a node (a :class:`~.node.Cia402Node`)."""

    store: ObjectStore
    errors: Errors
    emcy: EmcyProducer
    drive: Drive
    view: DriveView
    wheel: int
    nmt: NmtState
    now_s: float
    controller_fault: bool
    pending: Out

    def bump_comm(self) -> None: ...
    def event(self, kind: str, detail: str) -> None: ...


class EmcyLink:
    """The errors of ``node`` raised, cleared and announced; the EMCYs it consumes."""

    def __init__(self, node: EmcyNode) -> None:
        self.node = node
        for sub in range(1, 5):
            node.store.on_write(EMCY_CONSUMER, sub, self._consumer_written)

    # producer -------------------------------------------------------------------------------
    def cob(self) -> int | None:
        """COB-ID of this node's EMCYs (0x1014); None while invalid or stopped."""
        cob = self.node.store.get_int(EMCY_COB_ID)
        if cob & COB_ID_INVALID or self.node.nmt is NmtState.STOPPED:
            return None
        return cob & 0x7FF

    def error(self, code: EmcyCode | int, cause: str) -> None:
        """Raise ``code``: an event and its EMCY, unless it is active already."""
        data = self.node.errors.raise_(code, cause)
        if data is None:
            return
        self.node.event("flag", f"EMCY 0x{int(code):04X} {cause}")
        self._send(data)

    def clear(self, code: EmcyCode | int) -> None:
        """Clear ``code``: an event and the error reset EMCY, if it was active."""
        data = self.node.errors.clear(code)
        if data is None:
            return
        self.node.event("clear", f"EMCY 0x{int(code):04X} cleared")
        self._send(data)

    def fault(self, code: EmcyCode, cause: str) -> None:
        """An error that faults the drive (once: nothing while ``code`` is active)."""
        node = self.node
        if code in node.errors.active:
            return
        self.error(code, cause)
        node.event("fault", cause)
        node.drive.fault(cause)

    def _send(self, data: bytes) -> None:
        """Queue an EMCY; it leaves with the node's next output the inhibit time 0x1015 allows."""
        if self.cob() is not None:
            self.node.emcy.offer(data)

    def release(self, t_s: float) -> None:
        """EMCYs whose time has come into ``pending`` (dropped if EMCY went off meanwhile)."""
        node = self.node
        if not node.emcy.waiting:
            return
        cob = self.cob()
        for ready in node.emcy.release(t_s, node.store.get_int(EMCY_INHIBIT) * 1e-4):
            if cob is not None:
                node.pending.append((cob, ready))

    def fault_cleared(self) -> bool:
        """Fault reset: clear the errors whose cause is gone; True when none is left."""
        node = self.node
        view, w = node.view, node.wheel
        live = {
            EmcyCode.OVER_TEMPERATURE: view.temperature_c(w) >= view.temperature_limit_c(),
            EmcyCode.ENCODER: view.encoder_stuck(w),
            EmcyCode.INTERNAL_SOFTWARE: node.controller_fault,
        }
        for code in (*_COMM_FAULTS, *live):
            if not live.get(code, False):
                self.clear(code)
        return not any(live.values())

    # consumer -------------------------------------------------------------------------------
    def consumed(self) -> list[int]:
        """The COB-IDs of the valid entries of the EMCY consumer object 0x1028."""
        st = self.node.store
        out = []
        for sub in range(1, st.get_int(EMCY_CONSUMER, 0) + 1):
            value = st.get_int(EMCY_CONSUMER, sub)
            if not value & COB_ID_INVALID:
                out.append(value & 0x7FF)
        return out

    def _consumer_written(self, value: Value) -> None:
        reject_29_bit(value)
        self.node.bump_comm()

    def on_emcy(self, cob_id: int, data: bytes, t_s: float) -> bool:
        """A consumed EMCY: recorded in 0x2101, an event, the reaction of 0x2101 sub 4."""
        node = self.node
        if node.nmt is NmtState.STOPPED or len(data) != 8:
            return False
        node.now_s = t_s
        code, register = int.from_bytes(data[0:2], "little"), data[2]
        st = node.store
        st.put(EMCY_RECEIVED, 1, cob_id)
        st.put(EMCY_RECEIVED, 2, code)
        st.put(EMCY_RECEIVED, 3, register)
        what = f"EMCY 0x{code:04X} (register 0x{register:02X}) on 0x{cob_id:03X}"
        node.event("emcy", f"consumed {what}")
        reaction = st.get_int(EMCY_RECEIVED, 4)
        if code == EmcyCode.NO_ERROR:
            return True
        if reaction == EMCY_REACTION_QUICK_STOP:
            node.drive.quick_stop(f"consumed {what}")
        elif reaction == EMCY_REACTION_FAULT:
            node.event("fault", f"consumed {what}")
            node.drive.fault(f"consumed {what}")
        return True
