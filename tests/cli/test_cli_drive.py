"""``omnid drive``: the commands it sends and the frames it sees, printed as ``candump -L |
cantools decode --single-line`` prints them, with the configuration's DBC and ID offset."""

from __future__ import annotations

import re
import threading
import uuid
from pathlib import Path

import can
import pytest

from omnid.cli import main
from omnid.cli.drive import describe
from omnid.protocol import CanFrame, default_dbc_text
from omnid.protocol.decoded_text import DecodedText

DATA = Path(__file__).resolve().parents[1] / "protocol" / "data"
STAMP = re.compile(r"^\(\d+\.\d{6}\) ")


def answer_first_command(channel: str, replies: list[can.Message], ready: threading.Event) -> None:
    """On ``channel``: wait for the first frame, then send ``replies``."""
    with can.Bus(interface="virtual", channel=channel) as host:
        ready.set()
        assert host.recv(10.0) is not None
        for msg in replies:
            host.send(msg)


def drive(
    capsys: pytest.CaptureFixture[str], channel: str, replies: list[can.Message], *options: str
) -> list[str]:
    """``omnid drive`` for 0.3 s on a virtual ``channel``; its lines without the timestamps."""
    ready = threading.Event()
    host = threading.Thread(target=answer_first_command, args=(channel, replies, ready))
    host.start()
    assert ready.wait(5.0)
    argv = ["drive", "--interface", "virtual", "--channel", channel, "--duration-s", "0.3"]
    assert main([*argv, *options]) == 0
    host.join(5.0)
    return [STAMP.sub("", line) for line in capsys.readouterr().out.splitlines()]


def test_the_sent_commands_and_the_answers_in_cantools_form(
    capsys: pytest.CaptureFixture[str],
) -> None:
    channel = f"drive-{uuid.uuid4().hex[:8]}"
    feedback = can.Message(arbitration_id=0x181, data=bytes.fromhex("3E7A0400B2028C03"),
                           is_extended_id=False)  # fmt: skip
    status = can.Message(arbitration_id=0x281, data=bytes.fromhex("0200AB09C05D1A26"),
                         is_extended_id=False)  # fmt: skip
    unknown = can.Message(arbitration_id=0x123, data=b"\x01", is_extended_id=False)
    lines = drive(capsys, channel, [feedback, status, unknown], "--rpm", "100", "--period-s", "0.1")
    assert lines[:4] == [
        f"{channel} 201#E803000001000000 :: MC1_Command(TargetSpeed: 100.0 rpm, Mode: Speed, "
        "Counter: 0)",
        f"{channel} 181#3E7A0400B2028C03 :: MC1_Feedback(EncoderCount: 293438 counts, "
        "ActualSpeed: 690 rpm, Current: 0.908 A)",
        f"{channel} 281#0200AB09C05D1A26 :: MC1_Status(State: Enabled, Errors: 0, Voltage: "
        "2.475 V, SupplyVoltage: 24.0 V, Temperature: 26 degC, LastCounter: 38)",
        f"{channel} 123#01 :: Unknown frame id 291 (0x123)",
    ]
    assert lines[4] == (
        f"{channel} 201#E803000001010000 :: MC1_Command(TargetSpeed: 100.0 rpm, Mode: Speed, "
        "Counter: 1)"
    )
    assert len(lines) in (6, 7)  # a command every 0.1 s for 0.3 s


def test_a_users_dbc_and_id_offset(capsys: pytest.CaptureFixture[str]) -> None:
    channel = f"drive-{uuid.uuid4().hex[:8]}"
    # acme's Wheel2_Fb (0x312) moved by 0x20: big-endian ticks, rad/s, mA
    feedback = can.Message(arbitration_id=0x332, data=bytes.fromhex("00010203E8FF3800"),
                           is_extended_id=False)  # fmt: skip
    dbc = f"protocol.dbc='{DATA / 'acme.dbc'}'"
    lines = drive(capsys, channel, [feedback], "--node", "2", "--rpm", "-50", "--period-s", "1",
                  "--config", str(DATA / "acme.toml"), "--set", dbc,
                  "--set", "protocol.id_offset=0x20", "--ids", "120,332")  # fmt: skip
    assert lines == [
        f"{channel} 120#0000FF9C00000100 :: DriveCmd(Speed1: 0.0 rpm, Speed2: -50.0 rpm, "
        "Speed3: 0.0 rpm, Enable: Speed, Seq: 0)",
        f"{channel} 332#00010203E8FF3800 :: Wheel2_Fb(Ticks: 258 ticks, Speed: 10.0 rad/s, "
        "Current: -200 mA)",
    ]


def test_the_readme_samples_decode_as_shown() -> None:
    """Every decoded candump line of the README (cantools' and omnid drive's) is what
    ``omnid drive`` prints for its frame."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    sample = re.compile(r"^\(\d+\.\d{6}\) vcan0 ([0-9A-F]{3})#([0-9A-F]*) :: (.+)$", re.MULTILINE)
    found = sample.findall(readme)
    assert len(found) >= 10, found
    text = DecodedText(default_dbc_text())
    for ident, data, decoded in found:
        frame = CanFrame(int(ident, 16), bytes.fromhex(data))
        assert describe(frame, text) == f"{ident}#{data} :: {decoded}"
