"""omnid.dbc itself: loads in cantools, signals fit without overlap, cantools decode reads it."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import cantools
import pytest

from omnid.protocol import default_dbc_text

DBC_PATH = Path(__file__).parents[2] / "omnid" / "protocol" / "omnid.dbc"
DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def db() -> Any:
    return cantools.database.load_string(default_dbc_text(), database_format="dbc", strict=True)


def _signal_mask(message: Any, signal: Any) -> int:
    """Bits of ``signal`` found by letting cantools encode all-ones into it (others 0)."""
    raw = {s.name: 0 for s in message.signals}
    if signal.is_float:  # the NaN whose bit pattern is all ones
        raw[signal.name] = struct.unpack(
            "<f" if signal.length == 32 else "<d", b"\xff" * (signal.length // 8)
        )[0]
    else:
        raw[signal.name] = -1 if signal.is_signed else (1 << signal.length) - 1
    data = message.encode(raw, scaling=False, strict=False, padding=False)
    return int.from_bytes(data, "little")


@pytest.mark.parametrize("path", [DBC_PATH, DATA / "acme.dbc"], ids=["omnid", "acme"])
def test_signals_in_bounds_and_disjoint(path: Path) -> None:
    dbase: Any = cantools.database.load_file(path, strict=True)
    for message in dbase.messages:
        used = 0
        for signal in message.signals:
            mask = _signal_mask(message, signal)
            assert bin(mask).count("1") == signal.length, (message.name, signal.name)
            assert mask >> (8 * message.length) == 0, (message.name, signal.name)
            assert used & mask == 0, f"{message.name}.{signal.name} overlaps"
            used |= mask


def test_message_table_of_the_issue(db: Any) -> None:
    expected = {"MC_CommandAll": (0x210, 8), "Sync": (0x080, 1)}
    expected |= {"Kicker_Command": (0x300, 4), "Kicker_Status": (0x301, 6)}
    expected |= {"Kicker_Heartbeat": (0x708, 1)}  # the world's kicker board (docs/field.md)
    for n in (1, 2, 3):
        expected |= {
            f"MC{n}_Command": (0x200 + n, 8),
            f"MC{n}_Feedback": (0x180 + n, 8),
            f"MC{n}_Status": (0x280 + n, 8),
            f"MC{n}_Request": (0x600 + n, 8),
            f"MC{n}_Response": (0x580 + n, 8),
            f"MC{n}_Heartbeat": (0x700 + n, 1),
        }
    got = {m.name: (m.frame_id, m.length) for m in db.messages}
    assert got == expected
    assert all(not m.is_extended_frame for m in db.messages)
    assert [n.name for n in db.nodes] == ["Host", "MC1", "MC2", "MC3", "Kicker"]


def test_units_scales_value_tables_comments(db: Any) -> None:
    cmd = db.get_message_by_name("MC1_Command")
    speed = cmd.get_signal_by_name("TargetSpeed")
    assert (speed.scale, speed.unit, speed.is_signed, speed.length) == (0.1, "rpm", True, 32)
    assert cmd.get_signal_by_name("Mode").choices == {0: "Disable", 1: "Speed", 2: "Brake"}
    status = db.get_message_by_name("MC2_Status")
    assert status.get_signal_by_name("State").choices == {
        0: "Boot",
        1: "Disabled",
        2: "Enabled",
        3: "Fault",
    }
    assert status.get_signal_by_name("Voltage").unit == "V"
    assert "bit6 command-counter gap" in status.get_signal_by_name("Errors").comment
    req = db.get_message_by_name("MC3_Request")
    assert req.get_signal_by_name("Op").choices == {0x40: "Read", 0x23: "Write"}
    assert req.get_signal_by_name("Value").is_float
    resp = db.get_message_by_name("MC3_Response")
    assert resp.get_signal_by_name("Op").choices == {0x43: "ReadOk", 0x60: "WriteOk", 0x80: "Error"}
    assert resp.get_signal_by_name("ErrorCode").choices[5] == "BadLength"
    assert db.get_message_by_name("MC1_Feedback").cycle_time == 1
    assert db.get_message_by_name("MC1_Status").cycle_time == 10
    assert db.get_message_by_name("MC1_Heartbeat").cycle_time == 100
    for message in db.messages:
        assert message.comment, message.name
        for signal in message.signals:
            assert signal.comment, (message.name, signal.name)


CANDUMP_L = """\
(1700000000.000000) vcan0 201#E803000001050000
(1700000000.000100) vcan0 210#E80318FCFF7F0109
(1700000000.001000) vcan0 182#C01DFEFF48F4C409
(1700000000.002000) vcan0 283#03513930C05DFB2A
(1700000000.003000) vcan0 601#230100000000003F
(1700000000.003200) vcan0 581#600100000000003F
(1700000000.004000) vcan0 701#02
(1700000000.005000) vcan0 080#07
(1700000000.006000) vcan0 080#
"""

CANDUMP_DEFAULT = """\
  vcan0  201   [8]  E8 03 00 00 01 05 00 00
  vcan0  583   [8]  80 10 02 00 00 00 00 00
  vcan0  703   [1]  03
"""


def _cantools_decode(text: str, *args: str) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", *args, str(DBC_PATH)],
        input=text,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return done.stdout


def test_cantools_decode_reads_candump_log_format() -> None:
    out = _cantools_decode(CANDUMP_L, "--single-line")
    lines = out.splitlines()
    assert lines[0].endswith(":: MC1_Command(TargetSpeed: 100.0 rpm, Mode: Speed, Counter: 5)")
    assert "MC_CommandAll(TargetSpeed1: 1000 rpm, TargetSpeed2: -1000 rpm," in lines[1]
    assert (
        "MC2_Feedback(EncoderCount: -123456 counts, ActualSpeed: -3000 rpm, "
        "Current: 2.5 A)" in lines[2]
    )
    assert "MC3_Status(State: Fault, Errors: 81, Voltage: 12.345 V" in lines[3]
    assert "MC1_Request(Op: Write, Index: Kp, Value: 0.5)" in lines[4]
    assert "MC1_Response(Op: WriteOk, Index: Kp, ErrorCode: Ok, Value: 0.5)" in lines[5]
    assert "MC1_Heartbeat(State: Enabled)" in lines[6]
    assert "Sync(Counter: 7)" in lines[7]
    # a DLC 0 Sync is valid for omnid; strict cantools names the size mismatch
    assert lines[8].endswith(":: Wrong data size: 0 instead of 1 bytes")


def test_cantools_decode_reads_default_candump_format() -> None:
    out = _cantools_decode(CANDUMP_DEFAULT, "--single-line")
    assert "MC1_Command(TargetSpeed: 100.0 rpm, Mode: Speed, Counter: 5)" in out
    assert "MC3_Response(Op: Error, Index: MotorSpeed_radps, ErrorCode: ReadOnly" in out
    assert "MC3_Heartbeat(State: Fault)" in out


def test_cantools_decode_no_strict_shows_a_dlc_0_sync() -> None:
    out = _cantools_decode("(1.000000) vcan0 080#\n", "--single-line", "--no-strict")
    assert out.strip().endswith(":: Sync()")
