"""The injected faults of the CANopen catalogue on one node (``omnid control fault``, scenario
files, the pytest plugin).

:class:`CommFaults` holds the active faults (kind -> parameter) and applies them where they act:
mute and the PDO faults (dropout, freeze, wrong length) on every frame that leaves
(:meth:`CommFaults.transmit`), heartbeat stop on the producer heartbeat, the SDO faults (abort,
delay, drop, bad toggle) on the SDO server's answers, an injected EMCY as an error of the node.
Each action is counted in the node's ``counts`` (``fault_<kind>``). Restart is the node's own
(:meth:`~omnid.nodes.cia402.node.Cia402Node.set_fault`).
"""

from __future__ import annotations

from collections import Counter
from typing import Protocol

from omnid.nodes.bank_base import FaultKind
from omnid.nodes.cia402.emcy_link import EmcyLink
from omnid.nodes.cia402.emergency import Errors
from omnid.nodes.cia402.frame_pairs import Out
from omnid.nodes.cia402.pdo import PdoEngine
from omnid.nodes.cia402.sdo_server import SdoServer
from omnid.protocol.canopen import sdo as sdo_frames

_PDO_FAULTS = {FaultKind.PDO_DROPOUT, FaultKind.PDO_FREEZE, FaultKind.PDO_LENGTH}


class FaultedNode(Protocol):
    """What the fault catalogue reads and calls of a node (a :class:`~.node.Cia402Node`)."""

    counts: Counter[str]
    errors: Errors
    emcy_link: EmcyLink
    pdo: PdoEngine
    sdo: SdoServer
    pending: Out

    @property
    def sdo_tx(self) -> int: ...
    def take_pending(self) -> Out: ...


class CommFaults:
    """The catalogue's faults active on ``node`` and their effect on what it sends."""

    def __init__(self, node: FaultedNode) -> None:
        self.node = node
        #: injected faults -> their parameter
        self.active: dict[FaultKind, float] = {}
        self._frozen: dict[int, bytes] = {}  #: pdo_freeze: COB-ID -> the stale data
        self._delayed: list[tuple[float, int, bytes]] = []  #: sdo_delay: (due, COB-ID, data)

    def reset(self) -> None:
        """NMT reset: delayed SDO answers are forgotten."""
        self._delayed.clear()

    def set(self, fault: FaultKind, value: float, active: bool) -> None:
        """Inject (``active``) or clear ``fault`` (any but restart); ``value`` its parameter."""
        faults, node = self.active, self.node
        if fault is FaultKind.EMCY:
            code = int(value) if active else int(faults.get(fault, 0))
            if active:
                faults.pop(fault, None)
                if code in node.errors.active:
                    node.emcy_link.clear(code)
                node.emcy_link.error(code, f"injected EMCY 0x{code:04X}")
                faults[fault] = code
            elif fault in faults:
                faults.pop(fault)
                node.emcy_link.clear(code)
            return
        if not active:
            faults.pop(fault, None)
            if fault is FaultKind.PDO_FREEZE:
                self._frozen.clear()
            if fault is FaultKind.SDO_DELAY:
                node.pending += [(cob, data) for _, cob, data in self._delayed]
                self._delayed.clear()
            return
        faults[fault] = value
        if fault is FaultKind.PDO_FREEZE:
            self._frozen = {p.cob_id: p.last_data for p in node.pdo.tpdos if p.last_data}

    # outgoing frames ---------------------------------------------------------------------------
    def transmit(self, pairs: Out) -> Out:
        """What of ``pairs`` leaves the node: mute and the PDO faults act here."""
        faults = self.active
        if not faults or not pairs:
            return pairs
        counts = self.node.counts
        if FaultKind.MUTE in faults:
            counts["fault_mute"] += len(pairs)
            return []
        if not faults.keys() & _PDO_FAULTS:
            return pairs
        tpdo_ids = {p.cob_id for p in self.node.pdo.tpdos}
        out: Out = []
        for cob, data in pairs:
            if cob not in tpdo_ids:
                out.append((cob, data))
            elif FaultKind.PDO_DROPOUT in faults:
                counts["fault_pdo_dropout"] += 1
            else:
                if FaultKind.PDO_FREEZE in faults:
                    counts["fault_pdo_freeze"] += 1
                    data = self._frozen.setdefault(cob, data)
                if FaultKind.PDO_LENGTH in faults:
                    counts["fault_pdo_length"] += 1
                    n = int(faults[FaultKind.PDO_LENGTH])
                    data = data[:n].ljust(n, b"\0")
                out.append((cob, data))
        return out

    def heartbeat(self, beat: tuple[int, bytes]) -> Out:
        """A due producer heartbeat: sent, unless heartbeat stop is injected."""
        if FaultKind.HEARTBEAT_STOP in self.active:
            self.node.counts["fault_heartbeat_stop"] += 1
            return []
        return [beat]

    # SDO answers -------------------------------------------------------------------------------
    def on_sdo(self, data: bytes, t_s: float) -> Out:
        """The SDO server's answers to ``data`` as the SDO faults let them go, and the pending."""
        faults, node = self.active, self.node
        counts = node.counts
        if FaultKind.SDO_ABORT in faults:
            counts["fault_sdo_abort"] += 1
            node.sdo.reset()
            index = int.from_bytes(data[1:3], "little") if len(data) >= 3 else 0
            sub = data[3] if len(data) >= 4 else 0
            code = int(faults[FaultKind.SDO_ABORT])
            return [(node.sdo_tx, sdo_frames.abort(index, sub, code))]
        answers = node.sdo.handle(data, t_s)
        if FaultKind.SDO_TOGGLE in faults:
            answers = [self._bad_toggle(a) for a in answers]
        if FaultKind.SDO_DROP in faults and answers:
            counts["fault_sdo_drop"] += len(answers)
            answers = []
        if FaultKind.SDO_DELAY in faults and answers:
            counts["fault_sdo_delay"] += len(answers)
            due = t_s + faults[FaultKind.SDO_DELAY]
            self._delayed += [(due, node.sdo_tx, a) for a in answers]
            answers = []
        return [(node.sdo_tx, answer) for answer in answers] + node.take_pending()

    def _bad_toggle(self, answer: bytes) -> bytes:
        """A segment answer (server command 0 or 1) with its toggle bit (bit 4) flipped."""
        if answer[0] >> 5 not in (0, 1):
            return answer
        self.node.counts["fault_sdo_toggle"] += 1
        return bytes([answer[0] ^ 0x10]) + answer[1:]

    def due(self, t_s: float) -> Out:
        """Delayed SDO answers whose time has come."""
        if not self._delayed:
            return []
        due = [(cob, data) for when, cob, data in self._delayed if when <= t_s + 1e-9]
        self._delayed = [d for d in self._delayed if d[0] > t_s + 1e-9]
        return due
