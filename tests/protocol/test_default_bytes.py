"""Every message of omnid.dbc against literal bytes written by hand from the issue's table."""

from __future__ import annotations

import math

import pytest

from omnid.protocol import (
    CanFrame,
    Command,
    CommandAll,
    ErrorCode,
    ErrorFlag,
    Feedback,
    Heartbeat,
    Mode,
    Op,
    Protocol,
    Request,
    Response,
    State,
    Status,
    Sync,
    TypedFrame,
)

# (CAN ID, payload as candump shows it, typed frame). Worked out by hand:
# 100.0 rpm at 0.1 rpm/bit = 1000 = 0x000003E8; -250.5 rpm = -2505 = 0xFFFFF637;
# -123456 = 0xFFFE1DC0; 2.5 A = 2500 mA = 0x09C4; 12.345 V = 0x3039; 24 V = 24000 = 0x5DC0;
# float32 0.5 = 0x3F000000, 24.0 = 0x41C00000.
TABLE: list[tuple[int, str, TypedFrame]] = [
    (0x201, "E8 03 00 00 01 05 00 00", Command(1, 100.0, Mode.SPEED, 5)),
    (0x202, "37 F6 FF FF 02 FF 00 00", Command(2, -250.5, Mode.BRAKE, 255)),
    (0x203, "00 00 00 00 00 00 00 00", Command(3, 0.0, Mode.DISABLE, 0)),
    (0x210, "E8 03 18 FC FF 7F 01 09", CommandAll((1000.0, -1000.0, 32767.0), 1, 9)),
    (0x181, "10 27 00 00 E8 03 F4 01", Feedback(1, 10000, 1000.0, 0.5)),
    (0x182, "C0 1D FE FF 48 F4 C4 09", Feedback(2, -123456, -3000.0, 2.5)),
    (0x183, "FF FF FF 7F 00 80 00 80", Feedback(3, 2**31 - 1, -32768.0, -32.768)),
    (0x281, "01 00 00 00 00 00 19 00", Status(1, State.DISABLED, 0, 0.0, 0.0, 25.0, 0)),
    (
        0x282,
        "02 01 E8 FD E0 5D 28 07",
        Status(2, State.ENABLED, ErrorFlag.CURRENT_LIMIT, -0.536, 24.032, 40.0, 7),
    ),
    (0x283, "03 51 39 30 C0 5D FB 2A", Status(3, State.FAULT, 0x51, 12.345, 24.0, -5.0, 42)),
    (0x601, "23 01 00 00 00 00 00 3F", Request(1, Op.WRITE, 0x01, 0.5)),
    (0x602, "40 10 00 00 00 00 00 00", Request(2, Op.READ, 0x10, 0.0)),
    (0x603, "23 20 00 00 00 00 00 00", Request(3, Op.WRITE, 0x20, 0.0)),
    (0x581, "80 10 02 00 00 00 00 00", Response(1, Op.ERROR, 0x10, ErrorCode.READ_ONLY, 0.0)),
    (0x582, "60 01 00 00 00 00 00 3F", Response(2, Op.WRITE_OK, 0x01, 0, 0.5)),
    (0x583, "43 12 00 00 00 00 C0 41", Response(3, Op.READ_OK, 0x12, ErrorCode.OK, 24.0)),
    (0x701, "00", Heartbeat(1, State.BOOT)),
    (0x702, "02", Heartbeat(2, State.ENABLED)),
    (0x703, "03", Heartbeat(3, State.FAULT)),
    (0x080, "", Sync(None)),
    (0x080, "C8", Sync(200)),
]


def _bytes(text: str) -> bytes:
    return bytes.fromhex(text)


def _close(a: object, b: object) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)  # type: ignore[arg-type]
    return a == b


@pytest.mark.parametrize(("can_id", "payload", "typed"), TABLE)
def test_encode_gives_the_literal_bytes(
    proto: Protocol, can_id: int, payload: str, typed: TypedFrame
) -> None:
    assert proto.encode(typed) == CanFrame(can_id, _bytes(payload))


@pytest.mark.parametrize(("can_id", "payload", "typed"), TABLE)
def test_decode_of_the_literal_bytes(
    proto: Protocol, can_id: int, payload: str, typed: TypedFrame
) -> None:
    got = proto.decode(CanFrame(can_id, _bytes(payload)))
    assert type(got) is type(typed)
    for name in type(typed).__slots__:  # type: ignore[union-attr]
        assert _close(getattr(got, name), getattr(typed, name)), name


def test_table_covers_every_message_of_the_dbc(proto: Protocol) -> None:
    assert {e.frame_id for e in proto.entries} == {can_id for can_id, _p, _t in TABLE}
    assert len(proto.entries) == 20


def test_decimal_scalings_decode_to_the_nearest_float(proto: Protocol) -> None:
    got = proto.decode(CanFrame(0x282, _bytes("02 00 F0 11 00 00 00 00")))
    assert isinstance(got, Status)
    assert got.voltage_v == 4.592  # 0x11F0 = 4592 mV, not 4.5920000000000005


def test_decoded_ints_are_ints(proto: Protocol) -> None:
    got = proto.decode(CanFrame(0x182, _bytes("C0 1D FE FF 48 F4 C4 09")))
    assert isinstance(got, Feedback) and type(got.encoder_count) is int
    got = proto.decode(CanFrame(0x201, _bytes("E8 03 00 00 01 05 00 00")))
    assert isinstance(got, Command) and type(got.mode) is int and type(got.counter) is int
