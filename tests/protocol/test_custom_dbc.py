"""A second DBC (data/acme.dbc + data/acme.toml): other IDs, big-endian signals, all three speeds
in one frame, other scalings and units, optional roles left out. Bytes worked out by hand."""

from __future__ import annotations

import dataclasses
import math

import pytest

from omnid.protocol import (
    CanFrame,
    CommandAll,
    Feedback,
    FrameKind,
    Heartbeat,
    Protocol,
    ProtocolError,
    ProtocolParams,
    Rejected,
    RejectReason,
    Status,
    default_dbc_text,
    load_default_protocol,
)

RAD_S_TO_RPM = 60 / (2 * math.pi)

# DriveCmd 0x100: Speed1..3 int16 big-endian 0.5 rpm/bit (bytes 0-1, 2-3, 4-5); Enable bits 48-49
# and Seq bits 52-55 (little-endian) in byte 6. 100 rpm = 200 = 0x00C8; -50.5 = -101 = 0xFF9B;
# 1000 rpm = 2000 = 0x07D0; byte 6 = 1 | 10 << 4 = 0xA1.
# WheelN_Fb 0x310+N: Ticks int24 BE (0-2), Speed int16 BE 0.01 rad/s (3-4), Current int16 BE mA
# (5-6). -2 = 0xFFFFFE; 10 rad/s = 1000 = 0x03E8; 1500 mA = 0x05DC; -30000 mA = 0x8AD0.
# WheelN_Status 0x320+N, DLC 5: State 4 bits (0), Flags (1), BusVoltage uint16 BE 0.01 V (2-3),
# Temp uint8 0.5 degC offset -20 (4). 24.5 V = 2450 = 0x0992; 35 degC = 110 = 0x6E.
TABLE = [
    (0x100, "00 C8 FF 9B 07 D0 A1 00", CommandAll((100.0, -50.5, 1000.0), 1, 10)),
    (0x100, "00 00 00 00 00 00 02 00", CommandAll((0.0, 0.0, 0.0), 2, 0)),
    (0x312, "FF FF FE 03 E8 05 DC 00", Feedback(2, -2, 10 * RAD_S_TO_RPM, 1.5)),
    (0x311, "7F FF FF 80 00 8A D0 00", Feedback(1, 2**23 - 1, -327.68 * RAD_S_TO_RPM, -30.0)),
    (0x323, "02 05 09 92 6E", Status(3, 2, 5, 0.0, 24.5, 35.0, 0)),
    (0x321, "03 7F 00 00 00", Status(1, 3, 0x7F, 0.0, 0.0, -20.0, 0)),
]


@pytest.mark.parametrize(("can_id", "payload", "typed"), TABLE)
def test_encode(acme: Protocol, can_id: int, payload: str, typed: object) -> None:
    assert acme.encode(typed) == CanFrame(can_id, bytes.fromhex(payload))  # type: ignore[arg-type]


@pytest.mark.parametrize(("can_id", "payload", "typed"), TABLE)
def test_decode(acme: Protocol, can_id: int, payload: str, typed: object) -> None:
    got = acme.decode(CanFrame(can_id, bytes.fromhex(payload)))
    assert type(got) is type(typed)
    for name in type(typed).__slots__:  # type: ignore[attr-defined]
        a, b = getattr(got, name), getattr(typed, name)
        if isinstance(b, float):
            assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12), name
        elif isinstance(b, tuple):
            assert all(math.isclose(x, y) for x, y in zip(a, b, strict=True)), name
        else:
            assert a == b, name


def test_units_are_converted_to_the_typed_frame_units(acme: Protocol) -> None:
    got = acme.decode(CanFrame(0x313, bytes.fromhex("000000 0064 03E8 00".replace(" ", ""))))
    assert isinstance(got, Feedback)
    assert got.actual_speed_rpm == pytest.approx(1.0 * 60 / (2 * math.pi))  # 1.00 rad/s
    assert got.current_a == pytest.approx(1.0)  # 1000 mA


def test_encoder_count_wraps_at_the_24_bit_width(acme: Protocol) -> None:
    assert acme.encode(Feedback(1, 2**23, 0.0, 0.0)).data.hex(" ") == "80 00 00 00 00 00 00 00"
    assert acme.encode(Feedback(1, 2**24 + 7, 0.0, 0.0)).data[:3] == b"\x00\x00\x07"


def test_4_bit_counter_wraps_at_16(acme: Protocol) -> None:
    assert acme.encode(CommandAll((0.0, 0.0, 0.0), 1, 17)).data[6] == 0x11


def test_counter_modulus_is_the_signal_range(acme: Protocol) -> None:
    default = load_default_protocol()
    assert default.counter_modulus(FrameKind.COMMAND) == 256
    assert default.counter_modulus(FrameKind.SYNC) == 256
    assert default.counter_modulus(FrameKind.FEEDBACK) is None  # a kind without counter
    assert acme.counter_modulus(FrameKind.COMMAND_ALL) == 16
    assert acme.counter_modulus(FrameKind.COMMAND) is None  # a kind not in the protocol
    no_counter = Protocol.from_params(
        dataclasses.replace(ProtocolParams(), command_counter=""), default_dbc_text(), "x"
    )
    assert no_counter.counter_modulus(FrameKind.COMMAND) is None


def test_saturation_uses_the_custom_range(acme: Protocol) -> None:
    # [-8000|8000] rpm at 0.5 rpm/bit: 9000 rpm -> 16000 = 0x3E80, -9000 -> -16000 = 0xC180
    frame = acme.encode(CommandAll((9000.0, -9000.0, 0.0), 1, 0))
    assert frame.data.hex(" ") == "3e 80 c1 80 00 00 01 00"
    # Temp range [-20|107.5]: 500 degC -> raw 255
    assert acme.encode(Status(1, 0, 0, 0.0, 0.0, 500.0, 0)).data[4] == 255


def test_out_of_range_on_decode(acme: Protocol) -> None:
    # Speed1 = 0x4000 = 16384 -> 8192 rpm > 8000
    got = acme.decode(CanFrame(0x100, bytes.fromhex("4000000000000100")))
    assert got == Rejected(RejectReason.OUT_OF_RANGE, None, FrameKind.COMMAND_ALL)
    got = acme.decode(CanFrame(0x100, bytes.fromhex("0000000000000300")))  # Enable = 3
    assert isinstance(got, Rejected) and got.reason is RejectReason.OUT_OF_RANGE


def test_omitted_roles(acme: Protocol) -> None:
    assert acme.kinds == {FrameKind.COMMAND_ALL, FrameKind.FEEDBACK, FrameKind.STATUS}
    assert not acme.supports(FrameKind.HEARTBEAT)
    with pytest.raises(ProtocolError):
        acme.encode(Heartbeat(1, 2))
    # omnid.dbc IDs mean nothing here
    assert acme.decode(CanFrame(0x201, bytes(8))) == Rejected(RejectReason.UNKNOWN_ID)
    # status voltage and last counter are not in the protocol: decoded as 0, ignored on encode
    got = acme.decode(CanFrame(0x321, bytes(5)))
    assert isinstance(got, Status) and (got.voltage_v, got.last_counter) == (0.0, 0)
    assert acme.encode(Status(1, 0, 0, 12.0, 0.0, -20.0, 99)).data == bytes(5)


def test_frame_ids(acme: Protocol) -> None:
    assert acme.frame_id(FrameKind.COMMAND_ALL) == 0x100
    assert [acme.frame_id(FrameKind.FEEDBACK, n) for n in (1, 2, 3)] == [0x311, 0x312, 0x313]
    assert "acme.dbc" in acme.describe()
    assert not any(e.layout.uses_struct for e in acme.entries)  # shift/mask path throughout
