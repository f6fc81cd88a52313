"""Compile a parsed DBC plus a role mapping into per-message entries for the codec.

Pure module, run once at start-up: reads signal placement and scaling from the cantools database
:func:`omnid.protocol.codec.parse_dbc` parsed. Every problem is a
:class:`~omnid.protocol.roles.RoleError` naming the config key at fault.
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from omnid.protocol.fastpath import Arg, build_decoder, build_encoder
from omnid.protocol.fields import Field, raw_bounds, split_scale
from omnid.protocol.frames import (
    KICKER_KINDS,
    MESSAGE_KINDS,
    CanFrame,
    FrameKind,
    MessageKind,
    Rejected,
    RejectReason,
    TypedFrame,
)
from omnid.protocol.layout import Layout, SignalSpec
from omnid.protocol.roles import ROLE_BY_NAME, UNIT_FACTORS, Role, RoleError

NODES = (1, 2, 3)


@dataclass(frozen=True, slots=True)
class Entry:
    """One compiled message: where it sits, how to read/write it, how to build its frame."""

    kind: FrameKind
    node: int | None
    message: str
    frame_id: int
    is_extended: bool
    length: int
    empty: TypedFrame | None  #: what a DLC 0 frame decodes to, if the kind allows one
    layout: Layout
    fields: tuple[Field, ...]
    signals: tuple[str, ...]  #: DBC signal name of each field
    decode_data: Callable[[bytes], TypedFrame | Rejected]  #: payload of the right DLC -> frame
    encode_frame: Callable[[Any], CanFrame]  #: typed frame -> raw frame
    rej_fd: Rejected
    rej_remote: Rejected
    rej_dlc: Rejected
    rej_range: Rejected
    rej_ext: Rejected


def _slot_args(kind: MessageKind, node: int | None, fields: Sequence[Field]) -> list[Arg]:
    """Typed-frame constructor arguments: a field index where mapped, else the field default."""
    where = {(f.attr, f.slot): i for i, f in enumerate(fields)}
    args: list[Arg] = []
    for slot in dataclasses.fields(kind.frame_class):
        default = slot.default
        if slot.name == "node":
            args.append(repr(node))
        elif isinstance(default, tuple):  # one value per node (CommandAll speeds)
            args.append(tuple(where.get((slot.name, i), repr(d)) for i, d in enumerate(default)))
        else:
            args.append(where.get((slot.name, -1), repr(default)))
    return args


def _getter_expr(f: Field) -> str:
    return f"frame.{f.attr}[{f.slot}]" if f.slot >= 0 else f"frame.{f.attr}"


def _slow_encoder(
    fields: Sequence[Field], frame_id: int, is_extended: bool, layout: Layout
) -> Callable[[Any], CanFrame]:
    """Encoder tolerant of any value (None, strings, NaN for ints): each field's to_raw."""
    getters = [_getter(f) for f in fields]

    def encode(frame: Any) -> CanFrame:
        raws = [f.to_raw(get(frame)) for f, get in zip(fields, getters, strict=True)]
        return CanFrame(frame_id, layout.write(raws), is_extended)

    return encode


def _getter(f: Field) -> Callable[[Any], object]:
    if f.slot >= 0:
        slot = f.slot
        return lambda frame: frame.target_motor_rpm[slot]
    return operator.attrgetter(f.attr)


def _spec(sig: Any) -> SignalSpec:
    initial = sig.raw_initial if sig.raw_initial is not None else 0
    return SignalSpec(
        sig.name,
        sig.start,
        sig.length,
        sig.byte_order == "big_endian",
        bool(sig.is_signed),
        bool(sig.is_float),
        initial,
    )


def _field(role: Role, sig: Any, slot: int, key: str, text: str) -> Field:
    """Check that ``sig`` can carry ``role`` and precompute its conversion."""
    scale, offset = float(sig.scale), float(sig.offset)
    if role.is_int and (sig.is_float or scale != 1 or offset != 0):
        raise RoleError(
            key,
            text,
            f"an integer signal with scale 1 and offset 0 "
            f"(signal {sig.name} has ({scale:g},{offset:g}))",
        )
    if scale == 0:
        raise RoleError(key, text, f"a signal with non-zero scale (signal {sig.name})")
    factor = 1.0
    unit = (sig.unit or "").strip()
    if role.unit and unit:
        known = UNIT_FACTORS[role.unit]
        if unit not in known:
            raise RoleError(
                key,
                text,
                f"a signal in {role.unit} or one of {', '.join(known)} "
                f"(signal {sig.name} is in {unit!r})",
            )
        factor = known[unit]
    n = sig.length
    if sig.is_float:
        bit_lo, bit_hi = float("-inf"), float("inf")
    elif sig.is_signed:
        bit_lo, bit_hi = -(1 << (n - 1)), (1 << (n - 1)) - 1
    else:
        bit_lo, bit_hi = 0, (1 << n) - 1
    lo, hi = raw_bounds(
        sig.minimum, sig.maximum, scale, offset, bit_lo, bit_hi, integer=not sig.is_float
    )
    if lo > hi:
        raise RoleError(key, text, f"a signal whose [min|max] fits its bits (signal {sig.name})")
    identity = scale * factor == 1 and offset == 0
    return Field(
        role.attr,
        slot,
        role.is_int,
        role.wraps,
        bool(sig.is_float),
        *split_scale(scale * factor),
        offset * factor,
        lo,
        hi,
        1.7976931348623157e308 if n == 64 else 3.4028234663852886e38,
        exact=role.is_int or (bool(sig.is_float) and identity),
        bit_lo=bit_lo,
        bit_hi=bit_hi,
    )


def _message(db: Any, kind: FrameKind, node: int | None, items: Sequence[tuple[Role, str]]) -> Any:
    """The one DBC message that all roles of ``kind`` name for ``node``."""
    names = {}
    for role, text in items:
        name = text.partition(".")[0].replace("{n}", str(node))
        try:
            names[name] = db.get_message_by_name(name)
        except KeyError:
            known = ", ".join(sorted(m.name for m in db.messages)[:30])
            raise RoleError(
                f"protocol.{role.name}", text, f"a message of the DBC; {name} is not one ({known})"
            ) from None
    role, text = items[0]
    key = f"protocol.{role.name}"
    if len(names) != 1:
        others = ", ".join(f"{r.name}={t!r}" for r, t in items)
        raise RoleError(key, text, f"the same message for every {kind.value} role ({others})")
    name, message = names.popitem()
    if message.is_multiplexed() or getattr(message, "is_container", False):
        raise RoleError(key, text, f"a plain message; {name} is multiplexed or a container")
    if message.length > 8 or getattr(message, "is_fd", False):
        raise RoleError(key, text, f"a classic CAN message (DLC <= 8); {name} is CAN FD")
    return message


def _frame_id(message: Any, id_offset: int) -> int:
    frame_id = int(message.frame_id) + id_offset
    limit = 0x1FFFFFFF if message.is_extended_frame else 0x7FF
    if not 0 <= frame_id <= limit:
        raise RoleError(
            "protocol.id_offset",
            id_offset,
            f"an offset keeping every ID within 0..0x{limit:X} "
            f"({message.name} 0x{message.frame_id:X} would be 0x{frame_id:X})",
        )
    return frame_id


def compile_entry(
    db: Any, kind: FrameKind, node: int | None, items: Sequence[tuple[Role, str]], id_offset: int
) -> Entry:
    """Compile the message of ``kind`` for ``node`` (None for messages shared by all nodes)."""
    message = _message(db, kind, node, items)
    fields: list[Field] = []
    specs: list[SignalSpec] = []
    used: dict[str, str] = {}
    for role, text in items:
        key = f"protocol.{role.name}"
        signal_t = text.partition(".")[2]
        slots = [n - 1 for n in NODES] if role.per_signal_node else [-1]
        for slot in slots:
            name = signal_t.replace("{n}", str(slot + 1 if slot >= 0 else node))
            if not name:
                continue
            try:
                sig = message.get_signal_by_name(name)
            except KeyError:
                known = ", ".join(s.name for s in message.signals)
                raise RoleError(key, text, f"a signal of {message.name} ({known})") from None
            if name in used:
                raise RoleError(key, text, f"a signal not already used by {used[name]}")
            used[name] = role.name
            fields.append(_field(role, sig, slot, key, text))
            specs.append(_spec(sig))
    fixed = [_spec(s) for s in message.signals if s.name not in used]
    try:
        layout = Layout(specs, fixed, message.length)
    except ValueError as exc:
        raise RoleError(
            f"protocol.{items[0][0].name}", items[0][1], f"a message whose signals fit ({exc})"
        ) from None
    fid = _frame_id(message, id_offset)
    ext = bool(message.is_extended_frame)
    rej = {r: Rejected(r, node, kind) for r in RejectReason}
    spec = MESSAGE_KINDS[kind]
    node_arg = (node,) if spec.per_node else ()
    decode_data = build_decoder(
        layout.read,
        fields,
        _slot_args(spec, node, fields),
        spec.frame_class,
        rej[RejectReason.OUT_OF_RANGE],
    )
    encode_frame = build_encoder(
        layout.write,
        fields,
        [_getter_expr(f) for f in fields],
        fid,
        ext,
        _slow_encoder(fields, fid, ext, layout),
    )
    return Entry(
        kind,
        node,
        message.name,
        fid,
        ext,
        message.length,
        spec.frame_class(*node_arg) if spec.allow_empty else None,
        layout,
        tuple(fields),
        tuple(s.name for s in specs),
        decode_data,
        encode_frame,
        rej[RejectReason.FD_FRAME],
        rej[RejectReason.REMOTE_FRAME],
        rej[RejectReason.WRONG_DLC],
        rej[RejectReason.OUT_OF_RANGE],
        rej[RejectReason.EXTENDED_ID],
    )


def group_roles(
    roles: Mapping[str, str], kicker: bool = False
) -> dict[FrameKind, list[tuple[Role, str]]]:
    """Mapped roles by frame kind, checking which roles and kinds are required: the drives'
    kinds, or with ``kicker`` the kicker board's (:data:`KICKER_KINDS`)."""
    by_kind: dict[FrameKind, list[tuple[Role, str]]] = {}
    for name, text in roles.items():
        kind = ROLE_BY_NAME[name].kind
        if text and (kind in KICKER_KINDS) == kicker:
            by_kind.setdefault(kind, []).append((ROLE_BY_NAME[name], text))
    for kind, items in by_kind.items():
        mapped = {r.name for r, _t in items}
        for role in ROLE_BY_NAME.values():
            if role.kind is kind and role.required and role.name not in mapped:
                raise RoleError(
                    f"protocol.{role.name}",
                    "",
                    f"mapped, since other {kind.value} roles are ({', '.join(sorted(mapped))})",
                )
    if kicker:
        return by_kind
    if FrameKind.COMMAND not in by_kind and FrameKind.COMMAND_ALL not in by_kind:
        raise RoleError(
            "protocol.command_target_speed",
            "",
            "mapped, or command_all_target_speed: a protocol needs a speed command",
        )
    if FrameKind.FEEDBACK not in by_kind:
        raise RoleError(
            "protocol.feedback_encoder_count",
            "",
            "mapped (or feedback_actual_speed): a protocol needs feedback",
        )
    if (FrameKind.REQUEST in by_kind) != (FrameKind.RESPONSE in by_kind):
        raise RoleError(
            "protocol.request_op",
            roles.get("request_op", ""),
            "request and response roles mapped together, or neither",
        )
    return by_kind
