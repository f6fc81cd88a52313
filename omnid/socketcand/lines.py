"""The socketcand ASCII protocol: one ``< ... >`` element <-> a typed command or frame line.

Pure module (no I/O). Commands follow linux-can/socketcand's doc/protocol.md: IDs are hex,
8 digits meaning an extended ID; the DLC is 0-8; data bytes are hex, 1-2 digits each
(python-can sends them unpadded and lowercase). ``parse_command`` never raises: a bad
element gives :class:`Malformed` with the reason to put in the ``< error ... >`` answer.

>>> cmd = parse_command(b"< send 1AAAAAAA 2 1 f1 >")
>>> hex(cmd.frame.can_id), cmd.frame.data, cmd.frame.is_extended
('0x1aaaaaaa', b'\\x01\\xf1', True)
>>> parse_command(b"< send 123 9 >")
Malformed(reason="bad DLC '9': 0-8")
>>> format_frame(CanFrame(0x123, bytes([0x1A, 0x22, 0x03, 0x44])), 23.424242)
b'< frame 123 23.424242 1A220344 >'
"""

from __future__ import annotations

from dataclasses import dataclass

from omnid.protocol import CanFrame

HI = b"< hi >"
OK = b"< ok >"
ECHO = b"< echo >"

#: highest standard (11-bit) and extended (29-bit) identifier
MAX_STANDARD_ID = 0x7FF
MAX_EXTENDED_ID = 0x1FFFFFFF
#: longest channel name accepted by ``< open ... >`` (socketcand allows 16)
MAX_CHANNEL_CHARS = 16

#: mode switches socketcand knows; omnid serves ``rawmode`` and ``bcmmode``
MODES = ("rawmode", "bcmmode", "controlmode", "isotpmode")
#: commands socketcand knows that omnid answers with ``< error ... not supported >``
UNSUPPORTED = ("muxfilter", "statistics", "isotpconf", "sendpdu")


@dataclass(frozen=True, slots=True)
class Open:
    """``< open CHANNEL >``: select the bus."""

    channel: str


@dataclass(frozen=True, slots=True)
class SwitchMode:
    """``< rawmode >``, ``< bcmmode >``, ``< controlmode >``, ``< isotpmode >``."""

    mode: str


@dataclass(frozen=True, slots=True)
class Echo:
    """``< echo >``: the server answers ``< echo >`` (a ping)."""


@dataclass(frozen=True, slots=True)
class Send:
    """``< send ID DLC DATA* >``: one frame onto the bus."""

    frame: CanFrame


@dataclass(frozen=True, slots=True)
class AddJob:
    """``< add SECS USECS ID DLC DATA* >``: send ``frame`` every ``interval_s`` (BCM mode)."""

    interval_s: float
    frame: CanFrame


@dataclass(frozen=True, slots=True)
class UpdateJob:
    """``< update ID DLC DATA* >``: new content for a send job, timer untouched (BCM mode)."""

    frame: CanFrame


@dataclass(frozen=True, slots=True)
class DeleteJob:
    """``< delete ID >``: remove the send job of that ID (BCM mode)."""

    can_id: int
    is_extended: bool


@dataclass(frozen=True, slots=True)
class Subscribe:
    """``< subscribe SECS USECS ID >``: receive that ID, at most once per ``interval_s``."""

    interval_s: float
    can_id: int
    is_extended: bool


@dataclass(frozen=True, slots=True)
class Filter:
    """``< filter SECS USECS ID DLC MASK* >``: receive that ID when the masked data changes."""

    interval_s: float
    can_id: int
    is_extended: bool
    mask: bytes


@dataclass(frozen=True, slots=True)
class Unsubscribe:
    """``< unsubscribe ID >``: drop the subscriptions and filters of that ID (BCM mode)."""

    can_id: int
    is_extended: bool


@dataclass(frozen=True, slots=True)
class Unsupported:
    """A command socketcand knows that omnid does not serve (bus configuration, ISO-TP, ...)."""

    name: str


@dataclass(frozen=True, slots=True)
class Malformed:
    """An element that is not a valid command; ``reason`` goes into the error answer."""

    reason: str


Command = (
    Open
    | SwitchMode
    | Echo
    | Send
    | AddJob
    | UpdateJob
    | DeleteJob
    | Subscribe
    | Filter
    | Unsubscribe
    | Unsupported
    | Malformed
)


_WHITESPACE = str.maketrans("\t\r\n", "   ")


class _Bad(ValueError):
    """Internal: raised while parsing, turned into :class:`Malformed`."""


def _hex_id(token: str) -> tuple[int, bool]:
    """``"123"`` -> (0x123, False); 8 digits mean an extended ID (as socketcand)."""
    if not 1 <= len(token) <= 8 or not _is_hex(token):
        raise _Bad(f"bad CAN ID {token!r}: 1-3 hex digits, or 8 for an extended ID")
    value = int(token, 16)
    extended = len(token) == 8
    limit = MAX_EXTENDED_ID if extended else MAX_STANDARD_ID
    if value > limit:
        raise _Bad(f"CAN ID {token} out of range (max {limit:X})")
    return value, extended


def _is_hex(token: str) -> bool:
    return all(c in "0123456789abcdefABCDEF" for c in token)


def _decimal(token: str, what: str) -> int:
    if not token.isdigit() or len(token) > 10:
        raise _Bad(f"bad {what} {token!r}: a non-negative decimal number")
    return int(token)


def _interval(secs: str, usecs: str) -> float:
    return _decimal(secs, "seconds") + _decimal(usecs, "microseconds") * 1e-6


def _payload(tokens: list[str]) -> bytes:
    """``["2", "1", "f1"]`` (DLC then bytes) -> ``b"\\x01\\xf1"``."""
    if not tokens:
        raise _Bad("missing DLC")
    dlc_token, data = tokens[0], tokens[1:]
    if len(dlc_token) != 1 or not dlc_token.isdigit() or int(dlc_token) > 8:
        raise _Bad(f"bad DLC {dlc_token!r}: 0-8")
    dlc = int(dlc_token)
    if len(data) != dlc:
        raise _Bad(f"DLC {dlc} but {len(data)} data byte(s)")
    for byte in data:
        if not 1 <= len(byte) <= 2 or not _is_hex(byte):
            raise _Bad(f"bad data byte {byte!r}: 1-2 hex digits")
    return bytes(int(b, 16) for b in data)


def _frame(tokens: list[str]) -> CanFrame:
    """``[ID, DLC, DATA*]`` -> a classic data frame."""
    if not tokens:
        raise _Bad("missing CAN ID")
    can_id, extended = _hex_id(tokens[0])
    return CanFrame(can_id, _payload(tokens[1:]), is_extended=extended)


def _arity(name: str, args: list[str], count: int) -> None:
    if len(args) != count:
        raise _Bad(f"{name} takes {count} argument(s), got {len(args)}")


def _command(name: str, args: list[str]) -> Command:
    if name == "open":
        _arity(name, args, 1)
        if len(args[0]) > MAX_CHANNEL_CHARS:
            raise _Bad(f"channel name longer than {MAX_CHANNEL_CHARS} characters")
        return Open(args[0])
    if name in MODES:
        _arity(name, args, 0)
        return SwitchMode(name)
    if name == "echo":
        _arity(name, args, 0)
        return Echo()
    if name == "send":
        return Send(_frame(args))
    if name == "update":
        return UpdateJob(_frame(args))
    if name == "add":
        if len(args) < 4:
            raise _Bad("add takes SECS USECS ID DLC DATA*")
        return AddJob(_interval(args[0], args[1]), _frame(args[2:]))
    if name in ("delete", "unsubscribe"):
        _arity(name, args, 1)
        can_id, extended = _hex_id(args[0])
        return DeleteJob(can_id, extended) if name == "delete" else Unsubscribe(can_id, extended)
    if name == "subscribe":
        _arity(name, args, 3)
        can_id, extended = _hex_id(args[2])
        return Subscribe(_interval(args[0], args[1]), can_id, extended)
    if name == "filter":
        if len(args) < 4:
            raise _Bad("filter takes SECS USECS ID DLC MASK*")
        can_id, extended = _hex_id(args[2])
        return Filter(_interval(args[0], args[1]), can_id, extended, _payload(args[3:]))
    if name in UNSUPPORTED or (len(args) >= 1 and args[0] in ("B", "C")):
        return Unsupported(name if name in UNSUPPORTED else f"bus configuration {args[0]}")
    raise _Bad("unknown command")


def parse_command(element: bytes) -> Command:
    """One ``< ... >`` element (as cut by :class:`~omnid.socketcand.stream.ElementReader`)."""
    try:
        text = element.decode("ascii")
    except UnicodeDecodeError:
        return Malformed("not ASCII")
    if not (text.startswith("<") and text.endswith(">")):
        return Malformed("an element is < ... >")
    body = text[1:-1]
    if not body.translate(_WHITESPACE).isprintable():
        return Malformed("control characters in the element")
    tokens = body.split()
    if not tokens:
        return Malformed("empty element")
    try:
        return _command(tokens[0], tokens[1:])
    except _Bad as exc:
        return Malformed(str(exc))


def format_frame(frame: CanFrame, timestamp_s: float, spaced: bool = False) -> bytes:
    """``< frame ID SECS.USECS DATA >``: rawmode packs the data (``1A22``), BCM mode spaces it.

    A frame without data keeps the space before ``>`` (``< frame 080 1.000000  >``), as
    socketcand sends it and python-can's client expects.
    """
    ident = f"{frame.can_id:08X}" if frame.is_extended else f"{frame.can_id:03X}"
    data = frame.data.hex(" ").upper() + " " if spaced and frame.data else frame.data.hex().upper()
    return f"< frame {ident} {timestamp_s:.6f} {data} >".encode("ascii")


def format_error_frame(error_class: int, timestamp_s: float) -> bytes:
    """``< error CLASS SECS.USECS >``: a CAN error frame (class = its ID bits)."""
    return f"< error {error_class & MAX_EXTENDED_ID:03X} {timestamp_s:.6f} >".encode("ascii")


def format_error(reason: str) -> bytes:
    """``< error REASON >``: the answer to a command that failed (``<``/``>`` removed)."""
    clean = "".join(c for c in reason if c.isprintable() and c not in "<>")
    return f"< error {clean} >".encode("ascii", "replace")


def format_send(frame: CanFrame) -> bytes:
    """``< send ID DLC DATA* >`` as a client writes it (data unpadded lowercase hex)."""
    ident = f"{frame.can_id:08X}" if frame.is_extended else f"{frame.can_id:03X}"
    data = "".join(f" {b:x}" for b in frame.data)
    return f"< send {ident} {len(frame.data)}{data} >".encode("ascii")


def parse_frame(element: bytes) -> tuple[CanFrame, float]:
    """``< frame ID SECS.USECS DATA >`` (packed or spaced) -> (frame, timestamp); ValueError."""
    tokens = element.decode("ascii").strip("<> ").split()
    if len(tokens) < 3 or tokens[0] != "frame":
        raise ValueError(f"not a frame line: {element!r}")
    try:
        can_id, extended = _hex_id(tokens[1])
    except _Bad as exc:
        raise ValueError(str(exc)) from exc
    return CanFrame(can_id, bytes.fromhex("".join(tokens[3:])), extended), float(tokens[2])
