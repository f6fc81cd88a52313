# ruff: noqa: E501  (byte tables read best one row per line)
"""Byte tables of the socketcand protocol (linux-can/socketcand doc/protocol.md), both ways,
and python-can's own client formatter and parser against ours."""

from __future__ import annotations

import can
import pytest
from can.interfaces.socketcand import socketcand as pycan

from omnid.protocol import CanFrame
from omnid.socketcand import lines
from omnid.socketcand.stream import ElementReader, StreamError

# (element, command): the examples of doc/protocol.md, plus python-can's spelling
COMMANDS = [
    (b"< open can0 >", lines.Open("can0")),
    (b"< rawmode >", lines.SwitchMode("rawmode")),
    (b"< bcmmode >", lines.SwitchMode("bcmmode")),
    (b"< echo >", lines.Echo()),
    (b"< send 123 0 >", lines.Send(CanFrame(0x123, b""))),
    (b"< send 1AAAAAAA 2 1 f1 >", lines.Send(CanFrame(0x1AAAAAAA, b"\x01\xf1", True))),
    (b"< send 201 8 a b 0 ff 1 2 3 4 >", lines.Send(CanFrame(0x201, bytes.fromhex("0a0b00ff01020304")))),
    (b"<send 7FF 1 FF>", lines.Send(CanFrame(0x7FF, b"\xff"))),
    (b"< send 00000123 0 >", lines.Send(CanFrame(0x123, b"", True))),
    (b"< add 1 0 123 8 11 22 33 44 55 66 77 88 >", lines.AddJob(1.0, CanFrame(0x123, bytes.fromhex("1122334455667788")))),
    (b"< add 0 20000 123 4 42 42 42 42 >", lines.AddJob(0.02, CanFrame(0x123, b"BBBB"))),
    (b"< update 123 3 11 22 33 >", lines.UpdateJob(CanFrame(0x123, b"\x11\x22\x33"))),
    (b"< delete 123 >", lines.DeleteJob(0x123, False)),
    (b"< filter 0 0 123 1 FF >", lines.Filter(0.0, 0x123, False, b"\xff")),
    (b"< filter 1 500000 123 8 FF 00 F8 00 00 00 00 00 >", lines.Filter(1.5, 0x123, False, bytes.fromhex("ff00f80000000000"))),
    (b"< subscribe 0 0 123 >", lines.Subscribe(0.0, 0x123, False)),
    (b"< unsubscribe 123 >", lines.Unsubscribe(0x123, False)),
    (b"< muxfilter 0 0 123 2 FF 00 00 00 00 00 00 00 33 FF FF FF FF FF FF FF >", lines.Unsupported("muxfilter")),
    (b"< can0 B 1000000 875 0 0 0 0 0 0 >", lines.Unsupported("bus configuration B")),
    (b"< statistics 1000 >", lines.Unsupported("statistics")),
]  # fmt: skip


@pytest.mark.parametrize(("element", "command"), COMMANDS)
def test_command_table(element: bytes, command: lines.Command) -> None:
    assert lines.parse_command(element) == command


MALFORMED = [
    b"< send 123 9 1 2 3 4 5 6 7 8 9 >",
    b"< send 800 0 >",
    b"< send 123456789 0 >",
    b"< send 1234 0 >",  # 4 digits: standard, and above 7FF
    b"< send 123 1 >",
    b"< send 123 1 1 2 >",
    b"< send 123 A 1 2 3 4 5 6 7 8 9 10 >",
    b"< send -1 0 >",
    b"< add 0 x 123 0 >",
    b"< add 1 0 >",
    b"< subscribe 0 0 >",
    b"< open >",
    b"< open a_very_long_channel_name >",
    b"< rawmode now >",
    b"< hello >",
    b"send 123 0",
]


@pytest.mark.parametrize("element", MALFORMED)
def test_malformed_table(element: bytes) -> None:
    assert isinstance(lines.parse_command(element), lines.Malformed)


FRAMES = [  # (frame, timestamp, rawmode line, BCM line); rawmode example from doc/protocol.md
    (CanFrame(0x123, bytes.fromhex("1A220344")), 23.424242,
     b"< frame 123 23.424242 1A220344 >", b"< frame 123 23.424242 1A 22 03 44  >"),
    (CanFrame(0x80, b""), 1.5, b"< frame 080 1.500000  >", b"< frame 080 1.500000  >"),
    (CanFrame(0x1F998877, b"\x00\xff", True), 1417687245.814579,
     b"< frame 1F998877 1417687245.814579 00FF >", b"< frame 1F998877 1417687245.814579 00 FF  >"),
]  # fmt: skip


@pytest.mark.parametrize(("frame", "ts", "raw", "bcm"), FRAMES)
def test_frame_lines(frame: CanFrame, ts: float, raw: bytes, bcm: bytes) -> None:
    assert lines.format_frame(frame, ts) == raw
    assert lines.format_frame(frame, ts, spaced=True) == bcm
    assert lines.parse_frame(raw) == (frame, ts)
    assert lines.parse_frame(bcm) == (frame, ts)


@pytest.mark.parametrize(("frame", "ts", "raw", "bcm"), FRAMES)
def test_python_can_parses_our_frame_lines(
    frame: CanFrame, ts: float, raw: bytes, bcm: bytes
) -> None:
    msg = pycan.convert_ascii_message_to_can_message(raw.decode())
    assert (msg.arbitration_id, bytes(msg.data), msg.is_extended_id) == (
        frame.can_id,
        frame.data,
        frame.is_extended,
    )
    assert msg.timestamp == pytest.approx(ts, abs=1e-6)


@pytest.mark.parametrize(
    ("can_id", "data", "extended"),
    [
        (0x123, b"", False),
        (0x7FF, bytes(range(8)), False),
        (0x1AAAAAAA, b"\x01\xf1", True),
        (0, b"\x00", True),
    ],
)
def test_we_parse_python_can_send_lines(can_id: int, data: bytes, extended: bool) -> None:
    msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=extended)
    text = pycan.convert_can_message_to_ascii_message(msg).encode()
    frame = CanFrame(can_id, data, extended)
    assert lines.parse_command(text) == lines.Send(frame)
    assert lines.parse_command(lines.format_send(frame)) == lines.Send(frame)


def test_answers() -> None:
    assert (lines.HI, lines.OK, lines.ECHO) == (b"< hi >", b"< ok >", b"< echo >")
    assert lines.format_error("bad <x>\n") == b"< error bad x >"
    assert lines.format_error_frame(0x20000004, 2.0) == b"< error 004 2.000000 >"


STREAM = [  # (chunks, elements and errors)
    ([b"< hi >< ok >"], [b"< hi >", b"< ok >"]),
    ([b"< se", b"nd 123 0", b" >"], [b"< send 123 0 >"]),
    ([b"\r\n  < echo >\n"], [b"< echo >"]),
    ([b"xx< echo >yy"], [StreamError("garbage", 2), b"< echo >", StreamError("garbage", 2)]),
    ([b"xx", b"yy", b"< echo >"], [StreamError("garbage", 2), b"< echo >"]),
    ([b"< send 1 < echo >"], [StreamError("unterminated", 9), b"< echo >"]),
    ([b"<" + b"a" * 100], [StreamError("too_long", 101)]),
    ([b"<" + b"a" * 100, b"a" * 100, b">< echo >"], [StreamError("too_long", 101), b"< echo >"]),
    ([b"<" + b"a" * 100 + b"< echo >"], [StreamError("too_long", 101), b"< echo >"]),
    ([b"> < echo >"], [StreamError("garbage", 2), b"< echo >"]),
]


@pytest.mark.parametrize(("chunks", "expected"), STREAM)
def test_stream_table(chunks: list[bytes], expected: list[object]) -> None:
    reader = ElementReader(64)
    assert [e for chunk in chunks for e in reader.feed(chunk)] == expected


def test_stream_byte_by_byte_and_bounded() -> None:
    reader = ElementReader(64)
    data = b"< open vcan0 >< rawmode >< send 1AAAAAAA 2 1 f1 >"
    out = [e for i in range(len(data)) for e in reader.feed(data[i : i + 1])]
    assert out == [b"< open vcan0 >", b"< rawmode >", b"< send 1AAAAAAA 2 1 f1 >"]
    for _ in range(100):
        reader.feed(b"<" + b"x" * 10_000)
        assert reader.pending <= 64
