"""Encode saturates quantities to the DBC range and wraps rolling counters and encoder counts."""

from __future__ import annotations

import math

import pytest

from omnid.protocol import (
    CanFrame,
    Command,
    CommandAll,
    Feedback,
    Protocol,
    ProtocolError,
    Request,
    Response,
    Status,
    Sync,
)


def _hex(frame: CanFrame) -> str:
    return frame.data.hex(" ").upper()


def test_target_speed_saturates_at_the_dbc_range(proto: Protocol) -> None:
    # +-32767 rpm = +-327670 = 0x0004FFF6 / 0xFFFB000A at 0.1 rpm per bit
    assert _hex(proto.encode(Command(1, 1e9, 1, 0))) == "F6 FF 04 00 01 00 00 00"
    assert _hex(proto.encode(Command(1, -1e9, 1, 0))) == "0A 00 FB FF 01 00 00 00"
    assert _hex(proto.encode(Command(1, math.inf, 1, 0))) == "F6 FF 04 00 01 00 00 00"


def test_int16_fields_saturate_instead_of_wrapping(proto: Protocol) -> None:
    # 40000 rpm and 100 A do not fit int16: a real firmware sends 0x7FFF, not 40000 - 65536.
    frame = proto.encode(Feedback(1, 0, 40000.0, 100.0))
    assert _hex(frame) == "00 00 00 00 FF 7F FF 7F"
    frame = proto.encode(Feedback(1, 0, -40000.0, -100.0))
    assert _hex(frame) == "00 00 00 00 00 80 00 80"


def test_status_fields_saturate(proto: Protocol) -> None:
    # supply voltage is uint16 mV: -1 V -> 0, 70 V -> 65.535 V; temperature int8: 300 -> 127
    frame = proto.encode(Status(1, 2, 0, 0.0, -1.0, 300.0, 0))
    assert _hex(frame) == "02 00 00 00 00 00 7F 00"
    frame = proto.encode(Status(1, 2, 0, 0.0, 70.0, -300.0, 0))
    assert _hex(frame) == "02 00 00 00 FF FF 80 00"


def test_enum_fields_saturate_to_their_value_range(proto: Protocol) -> None:
    # Mode has range [0|2] and State [0|3] in the DBC
    assert _hex(proto.encode(Command(1, 0.0, 7, 0))) == "00 00 00 00 02 00 00 00"
    assert _hex(proto.encode(Status(1, 9, 0, 0.0, 0.0, 0.0, 0))) == "03 00 00 00 00 00 00 00"


def test_encoder_count_wraps_at_int32(proto: Protocol) -> None:
    # pass the unwrapped count: 2**31 -> -2**31, 2**32 + 5 -> 5, -2**31 - 1 -> 2**31 - 1
    assert _hex(proto.encode(Feedback(1, 2**31, 0.0, 0.0))) == "00 00 00 80 00 00 00 00"
    assert _hex(proto.encode(Feedback(1, 2**32 + 5, 0.0, 0.0))) == "05 00 00 00 00 00 00 00"
    assert _hex(proto.encode(Feedback(1, -(2**31) - 1, 0.0, 0.0))) == "FF FF FF 7F 00 00 00 00"


def test_counters_wrap(proto: Protocol) -> None:
    assert _hex(proto.encode(Command(1, 0.0, 1, 256 + 3))) == "00 00 00 00 01 03 00 00"
    assert _hex(proto.encode(CommandAll((0.0, 0.0, 0.0), 1, -1))) == "00 00 00 00 00 00 01 FF"
    assert _hex(proto.encode(Status(1, 0, 0, 0.0, 0.0, 0.0, 300))) == "00 00 00 00 00 00 00 2C"
    assert _hex(proto.encode(Sync(257))) == "01"


def test_missing_counter_encodes_as_zero_and_sync_without_counter_is_dlc_0(proto: Protocol) -> None:
    assert _hex(proto.encode(Command(1, 0.0, 1, None))) == "00 00 00 00 01 00 00 00"
    assert proto.encode(Sync(None)) == CanFrame(0x080, b"")


def test_nan_encodes_as_zero_for_integer_signals(proto: Protocol) -> None:
    assert _hex(proto.encode(Feedback(2, 0, math.nan, math.nan))) == "00 00 00 00 00 00 00 00"


def test_rounding_to_the_nearest_step(proto: Protocol) -> None:
    # 0.123 A -> 123 mA; 12.34 rpm -> 123.4 -> 123 (0.1 rpm/bit); 12.36 -> 124
    assert _hex(proto.encode(Feedback(1, 0, 0.0, 0.123))) == "00 00 00 00 00 00 7B 00"
    assert _hex(proto.encode(Command(1, 12.34, 1, 0)))[:11] == "7B 00 00 00"
    assert _hex(proto.encode(Command(1, 12.36, 1, 0)))[:11] == "7C 00 00 00"


def test_float32_values_beyond_float32_saturate(proto: Protocol) -> None:
    # 1e39 does not fit float32: +max (0x7F7FFFFF), not an OverflowError
    assert _hex(proto.encode(Response(1, 0x43, 1, 0, 1e39))) == "43 01 00 00 FF FF 7F 7F"
    assert _hex(proto.encode(Response(1, 0x43, 1, 0, -1e39))) == "43 01 00 00 FF FF 7F FF"
    assert _hex(proto.encode(Request(1, 0x23, 1, math.inf))) == "23 01 00 00 00 00 80 7F"
    assert proto.encode(Request(1, 0x23, 1, math.nan)).data[4:] == b"\x00\x00\xc0\x7f"


def test_encode_of_a_node_outside_1_to_3_is_a_clear_error(proto: Protocol) -> None:
    with pytest.raises(ProtocolError, match="no message for"):
        proto.encode(Feedback(4, 0, 0.0, 0.0))


def test_encode_of_an_unsupported_kind_is_a_clear_error(acme: Protocol) -> None:
    with pytest.raises(ProtocolError, match="no message for"):
        acme.encode(Command(1, 0.0, 1, 0))


def test_numpy_values_encode_like_python_numbers(proto: Protocol) -> None:
    np = pytest.importorskip("numpy")
    plain = proto.encode(Feedback(1, 2**31 + 1, 1234.4, 0.5))
    for cast in (np.float64, np.float32):
        got = proto.encode(Feedback(1, np.int64(2**31 + 1), cast(1234.4), cast(0.5)))  # type: ignore[arg-type]
        assert got == plain, cast
    assert proto.encode(Feedback(1, np.uint32(7), np.int16(-3), np.int64(2))).data == bytes.fromhex(
        "07000000FDFFD007"
    )  # type: ignore[arg-type]
    assert proto.encode(Feedback(1, np.float64(5.0), 0.0, 0.0)).data[:4] == b"\x05\x00\x00\x00"  # type: ignore[arg-type]
