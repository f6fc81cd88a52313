"""Raw signal layouts (struct and shift/mask paths) against cantools on odd placements."""

from __future__ import annotations

import random
from typing import Any

import cantools
import pytest

from omnid.protocol.layout import Layout, SignalSpec, check_placement

ODD_DBC = """VERSION ""
BU_: A
BO_ 16 Mixed: 8 A
 SG_ LeSigned12 : 3|12@1- (1,0) [0|0] "" A
 SG_ BeUnsigned12 : 21|12@0+ (1,0) [0|0] "" A
 SG_ BeSigned5 : 39|5@0- (1,0) [0|0] "" A
 SG_ LeBit : 34|1@1+ (1,0) [0|0] "" A
 SG_ Le20 : 41|20@1+ (1,0) [0|0] "" A
BO_ 17 BigAligned: 8 A
 SG_ B16 : 7|16@0- (1,0) [0|0] "" A
 SG_ B32 : 39|32@0+ (1,0) [0|0] "" A
BO_ 18 LittleAligned: 6 A
 SG_ L8 : 0|8@1- (1,0) [0|0] "" A
 SG_ L16 : 16|16@1+ (1,0) [0|0] "" A
 SG_ L16b : 32|16@1+ (1,0) [0|0] "" A
"""


def _spec(sig: Any, initial: int = 0) -> SignalSpec:
    return SignalSpec(
        sig.name,
        sig.start,
        sig.length,
        sig.byte_order == "big_endian",
        sig.is_signed,
        sig.is_float,
        initial,
    )


def _random_raw(rng: random.Random, sig: Any) -> int:
    if sig.is_signed:
        return rng.randint(-(1 << sig.length - 1), (1 << sig.length - 1) - 1)
    return rng.randint(0, (1 << sig.length) - 1)


@pytest.mark.parametrize(
    ("name", "uses_struct"), [("Mixed", False), ("BigAligned", True), ("LittleAligned", True)]
)
def test_layout_matches_cantools(name: str, uses_struct: bool) -> None:
    message = cantools.database.load_string(ODD_DBC).get_message_by_name(name)  # type: ignore[union-attr]
    layout = Layout([_spec(s) for s in message.signals], [], message.length)
    assert layout.uses_struct is uses_struct
    rng = random.Random(7)
    for _ in range(300):
        raws = {s.name: _random_raw(rng, s) for s in message.signals}
        payload = message.encode(raws, scaling=False, strict=False, padding=False)
        assert layout.write([raws[s.name] for s in message.signals]) == payload
        assert list(layout.read(payload)) == [raws[s.name] for s in message.signals]


def test_unread_signals_are_written_with_their_initial_value() -> None:
    message = cantools.database.load_string(ODD_DBC).get_message_by_name("Mixed")  # type: ignore[union-attr]
    sigs = {s.name: s for s in message.signals}
    read = [_spec(sigs["LeSigned12"])]
    fixed = [_spec(sigs["BeSigned5"], initial=-3), _spec(sigs["LeBit"], initial=1)]
    layout = Layout(read, fixed, 8)
    expected = message.encode(
        {"LeSigned12": -100, "BeUnsigned12": 0, "BeSigned5": -3, "LeBit": 1, "Le20": 0},
        scaling=False,
        padding=False,
    )
    assert layout.write([-100]) == expected
    assert list(layout.read(expected)) == [-100]


def test_struct_path_with_gaps_and_unread_signals() -> None:
    # bytes 0-1 int16 read, byte 3 uint8 fixed at 0xAB, bytes 4-7 int32 read
    read = [SignalSpec("a", 0, 16, False, True, False), SignalSpec("c", 32, 32, False, True, False)]
    fixed = [SignalSpec("b", 24, 8, False, False, False, 0xAB)]
    layout = Layout(read, fixed, 8)
    assert layout.uses_struct
    assert layout.write([-2, 1]).hex(" ") == "fe ff 00 ab 01 00 00 00"
    assert list(layout.read(bytes.fromhex("feff00ab01000000"))) == [-2, 1]


def test_placement_errors() -> None:
    a = SignalSpec("a", 0, 16, False, False, False)
    assert (
        check_placement([a, SignalSpec("b", 8, 8, False, False, False)], 8)
        == "signals a and b overlap at bit 8"
    )
    assert "outside the 2-byte payload" in str(
        check_placement([SignalSpec("c", 15, 16, True, False, False)], 2)
    )
    with pytest.raises(ValueError, match="overlap"):
        Layout([a, a], [], 8)
