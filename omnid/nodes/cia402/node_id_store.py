"""The node-ID of one node and where it is kept: LSS (CiA 305) and the state file.

LSS configures a *pending* node-ID (:class:`~omnid.nodes.cia402.lss_slave.LssSlave`); "store
configuration" writes it to the node's state file with the values 0x1010 saved, and the next
NMT reset (communication or node) makes it the node's ID, with the object dictionary of that
ID. 0x1010 save and 0x1011 load write the state file too (:meth:`NodeIdStore.persist`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from omnid.nodes.cia402.lss_slave import LssSlave
from omnid.nodes.cia402.state_file import StateFile
from omnid.nodes.cia402.store import ObjectStore
from omnid.protocol.canopen.eds import ObjectDictionary
from omnid.protocol.canopen.lss import ConfigError
from omnid.protocol.canopen.sdo import SdoAbort, SdoAbortCode


class IdentifiedNode(Protocol):
    """What the node-ID store reads and sets of a node (a :class:`~.node.Cia402Node`)."""

    store: ObjectStore
    state_file: StateFile
    lss: LssSlave
    node_id: int
    stored_id: int | None

    def event(self, kind: str, detail: str) -> None: ...


class NodeIdStore:
    """The node-ID of ``node``: LSS's answers, storing it, taking it; ``od_for`` by node-ID."""

    def __init__(self, node: IdentifiedNode, od_for: Callable[[int], ObjectDictionary]) -> None:
        self.node = node
        self._od_for = od_for

    def on_lss(self, data: bytes) -> tuple[bytes | None, str]:
        """A frame on 0x7E5: the answer's data for 0x7E4 (or None) and the outcome counted."""
        lss = self.node.lss
        answer, outcome = lss.handle(data)
        if outcome in ("node_id_configured", "stored"):
            self.node.event("lss", f"{outcome}: node-ID {lss.pending_id}")
        return answer, outcome

    def store_node_id(self, node_id: int) -> int:
        """LSS store configuration: the pending node-ID into the state file."""
        node = self.node
        try:
            node.state_file.write(node.store.saved, node_id)
        except OSError as exc:
            node.event("lss", f"store configuration failed: {exc}")
            return ConfigError.STORAGE_ACCESS
        node.stored_id = node_id
        return ConfigError.SUCCESS

    def persist(self) -> None:
        """0x1010 save / 0x1011 load: the saved values into the state file (if configured)."""
        node = self.node
        try:
            node.state_file.write(node.store.saved, node.stored_id)
        except OSError as exc:
            node.event("param", f"state file not written: {exc}")
            raise SdoAbort(SdoAbortCode.CANNOT_STORE) from exc

    def take_pending(self) -> None:
        """Reset communication: the node-ID LSS configured takes effect (CiA 305)."""
        node = self.node
        new = node.lss.pending_id
        if new == node.node_id:
            return
        old_od = node.store.od
        saved = node.store.saved
        for k in list(saved):  # saved COB-IDs that were the old defaults follow the node-ID
            entry = old_od.entries.get(k)
            if entry is not None and k >> 8 < 0x2000 and saved[k] == entry.default:
                del saved[k]
        node.store.od = self._od_for(new)
        node.event("lss", f"node-ID {node.node_id} -> {new}")
        node.node_id = node.lss.active_id = new
