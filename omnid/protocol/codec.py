"""The codec: bytes <-> typed frames, compiled once from DBC text and a role mapping.

``decode`` never raises: it returns a typed frame or a :class:`Rejected`. ``encode`` gives the
exact payload (unused bits 0), saturating values to the signal's DBC range like a real firmware
filling an int16 field, and wrapping rolling counters and the encoder count. Pure module.

>>> from omnid.protocol import Feedback
>>> roles = {"command_target_speed": "MC{n}_Command.TargetSpeed",
...          "command_mode": "MC{n}_Command.Mode", "command_counter": "MC{n}_Command.Counter",
...          "feedback_encoder_count": "MC{n}_Feedback.EncoderCount",
...          "feedback_actual_speed": "MC{n}_Feedback.ActualSpeed",
...          "feedback_current": "MC{n}_Feedback.Current"}
>>> proto = Protocol.from_dbc_text(DBC_EXAMPLE, roles)
>>> proto.encode(Feedback(1, 10000, 1000.0, 0.5)).data.hex(" ")
'10 27 00 00 e8 03 f4 01'
>>> proto.decode(CanFrame(0x201, bytes.fromhex("e803000001050000")))
Command(node=1, target_motor_rpm=100.0, mode=1, counter=5)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omnid.protocol.compile import NODES, Entry, compile_entry, group_roles
from omnid.protocol.frames import (
    MESSAGE_KINDS,
    CanFrame,
    FrameKind,
    Rejected,
    RejectReason,
    TypedFrame,
)
from omnid.protocol.roles import ProtocolError, ProtocolParams, RoleError, check_role_text

_EXAMPLE_NODE = """
BO_ {cmd} MC{n}_Command: 8 Host
 SG_ TargetSpeed : 0|32@1- (0.1,0) [-32767|32767] "rpm" MC{n}
 SG_ Mode : 32|8@1+ (1,0) [0|2] "" MC{n}
 SG_ Counter : 40|8@1+ (1,0) [0|255] "" MC{n}
BO_ {fb} MC{n}_Feedback: 8 MC{n}
 SG_ EncoderCount : 0|32@1- (1,0) [-2147483648|2147483647] "counts" Host
 SG_ ActualSpeed : 32|16@1- (1,0) [-32768|32767] "rpm" Host
 SG_ Current : 48|16@1- (0.001,0) [-32.768|32.767] "A" Host
"""
#: A minimal DBC (commands and feedback of three nodes) for examples and doctests.
DBC_EXAMPLE = 'VERSION ""\nBU_: Host MC1 MC2 MC3\n' + "".join(
    _EXAMPLE_NODE.format(n=n, cmd=0x200 + n, fb=0x180 + n) for n in (1, 2, 3)
)

_ERROR = Rejected(RejectReason.ERROR_FRAME)
_UNKNOWN = Rejected(RejectReason.UNKNOWN_ID)
_EXTENDED = Rejected(RejectReason.EXTENDED_ID)
_FD = Rejected(RejectReason.FD_FRAME)
_MALFORMED = Rejected(RejectReason.MALFORMED)


def parse_dbc(text: str, name: str = "DBC") -> Any:
    """Parse DBC text with cantools (strict: overlapping signals are an error)."""
    import cantools  # here: a command that never parses a DBC does not load cantools

    try:
        return cantools.database.load_string(text, database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises several unrelated types
        raise RoleError("protocol.dbc", name, f"a DBC that parses ({exc})") from None


def shifted_dbc_text(text: str, id_offset: int) -> str:
    """The DBC with every frame ID moved by ``id_offset``, for ``cantools decode`` of a bus
    where omnid runs with ``protocol.id_offset`` (comments, value tables and units kept)."""
    db = parse_dbc(text)
    for message in db.messages:
        message.frame_id += id_offset
    db.refresh()
    return str(db.as_dbc_string())


def _mapping_of(mapping: Mapping[str, str] | ProtocolParams | None) -> dict[str, str]:
    if mapping is None:
        return ProtocolParams().roles()
    if isinstance(mapping, ProtocolParams):
        return mapping.roles()
    roles = {k: v for k, v in mapping.items() if v}
    for name, text in roles.items():
        check_role_text(name, text)
    return roles


class Protocol:
    """A compiled protocol: dispatch by CAN ID for decode, by (frame type, node) for encode."""

    def __init__(self, entries: list[Entry], name: str, id_offset: int) -> None:
        self.name = name
        self.id_offset = id_offset
        self.entries = tuple(entries)
        self._std: dict[int, Entry] = {}
        self._ext: dict[int, Entry] = {}
        self._enc: dict[tuple[type, int | None], Entry] = {}
        for e in entries:
            table = self._ext if e.is_extended else self._std
            if e.frame_id in table:
                raise ProtocolError(
                    f"{e.message} and {table[e.frame_id].message} share ID 0x{e.frame_id:X}"
                )
            table[e.frame_id] = e
            self._enc[(MESSAGE_KINDS[e.kind].frame_class, e.node)] = e
        self.kinds = frozenset(e.kind for e in entries)

    @classmethod
    def from_dbc_text(
        cls,
        text: str,
        mapping: Mapping[str, str] | ProtocolParams | None = None,
        id_offset: int = 0,
        name: str = "custom DBC",
    ) -> Protocol:
        """Compile ``text`` (a DBC) with a role mapping (None = the omnid.dbc roles)."""
        roles = _mapping_of(mapping)
        db = parse_dbc(text, name)
        entries = []
        for kind, items in group_roles(roles).items():
            for node in NODES if MESSAGE_KINDS[kind].per_node else (None,):
                entries.append(compile_entry(db, kind, node, items, id_offset))
        return cls(entries, name, id_offset)

    @classmethod
    def kicker_from_dbc_text(
        cls,
        text: str,
        mapping: Mapping[str, str] | ProtocolParams | None = None,
        id_offset: int = 0,
        name: str = "custom DBC",
    ) -> Protocol:
        """The kicker board's messages of ``text`` (its roles of the mapping). A kind left at
        the omnid.dbc roles whose message the DBC lacks is left out: a user's DBC without
        kicker frames has no kicker board (:meth:`supports` says so); a role set to a
        message or signal the DBC lacks is a :class:`RoleError`."""
        roles = _mapping_of(mapping)
        defaults = ProtocolParams().roles()
        db = parse_dbc(text, name)
        present = {m.name for m in db.messages}
        entries = []
        for kind, items in group_roles(roles, kicker=True).items():
            untouched = all(defaults.get(r.name) == t for r, t in items)
            if untouched and items[0][1].partition(".")[0] not in present:
                continue
            entries.append(compile_entry(db, kind, None, items, id_offset))
        return cls(entries, name, id_offset)

    @classmethod
    def from_params(cls, params: ProtocolParams, text: str, name: str) -> Protocol:
        """Compile with the mapping and ID offset of a ``protocol`` config section."""
        return cls.from_dbc_text(text, params, params.id_offset, name)

    def supports(self, kind: FrameKind) -> bool:
        """Whether the protocol has messages of ``kind``."""
        return kind in self.kinds

    def frame_id(self, kind: FrameKind, node: int | None = None) -> int:
        """CAN ID of the message of ``kind`` for ``node`` (None for shared messages)."""
        for e in self.entries:
            if e.kind is kind and e.node == node:
                return e.frame_id
        raise ProtocolError(f"no {kind.value} message for node {node} in {self.name}")

    def counter_modulus(self, kind: FrameKind) -> int | None:
        """Modulus of the rolling ``counter`` of ``kind`` (256 for a uint8 signal); None when
        the protocol has no such kind or maps no counter for it."""
        for e in self.entries:
            if e.kind is kind:
                for f in e.fields:
                    if f.attr == "counter":
                        return int(f.raw_hi - f.raw_lo) + 1
                return None
        return None

    def describe(self) -> str:
        """One line for logs: name, messages, ID offset."""
        kinds = ", ".join(k.value for k in FrameKind if k in self.kinds)
        return f"{self.name} (+0x{self.id_offset:X}): {len(self.entries)} messages: {kinds}"

    def decode(self, frame: CanFrame) -> TypedFrame | Rejected:
        """The typed frame for ``frame``, or why it was rejected. Never raises."""
        try:
            return self._decode(frame)
        except Exception:  # malformed attributes (data not bytes, ...): count, don't crash
            return _MALFORMED

    def _decode(self, frame: CanFrame) -> TypedFrame | Rejected:
        if frame.is_error:
            return _ERROR
        entry = (self._ext if frame.is_extended else self._std).get(frame.can_id)
        if entry is None:
            return self._unknown(frame)
        if frame.is_fd:
            return entry.rej_fd
        if frame.is_remote:
            return entry.rej_remote
        data = frame.data
        if len(data) != entry.length:
            if entry.empty is not None and not data:
                return entry.empty
            return entry.rej_dlc
        return entry.decode_data(data)

    def _unknown(self, frame: CanFrame) -> Rejected:
        if frame.is_extended:
            std = self._std.get(frame.can_id)
            if std is not None:
                return std.rej_ext
            if not self._ext:
                return _EXTENDED
        if frame.is_fd:
            return _FD
        return _UNKNOWN

    def encode(self, frame: TypedFrame) -> CanFrame:
        """The raw frame for ``frame``; raises ProtocolError if its kind/node is not mapped."""
        entry = self._enc.get((type(frame), getattr(frame, "node", None)))
        if entry is None:
            raise ProtocolError(f"{self.name} has no message for {frame!r}")
        if entry.empty is not None and frame == entry.empty:  # Sync without counter: DLC 0
            return CanFrame(entry.frame_id, b"", entry.is_extended)
        return entry.encode_frame(frame)
