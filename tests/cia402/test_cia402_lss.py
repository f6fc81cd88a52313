"""LSS (CiA 305) on 0x7E5 (master) / 0x7E4 (slave): byte tables from the standard's frames.

Every frame is 8 bytes, byte 0 the command specifier. The LSS address is 0x1018 subs 1..4:
vendor 0x00000000, product 0x00000402, revision 0x00010000, serial = the configured node-ID.
"""

from __future__ import annotations

from omnid.protocol.canopen.ds402 import DriveState
from tests.cia402.cia402_rig import Rig, h

WAITING, CONFIGURATION = "04 00 00 00 00 00 00 00", "04 01 00 00 00 00 00 00"


def lss(rig: Rig, frame: str) -> list[bytes]:
    return [d for i, d in rig.send(0x7E5, frame) if i == 0x7E4]


def select_node_2(rig: Rig) -> list[bytes]:
    """Switch state selective with node 2's address: vendor, product, revision, serial."""
    out: list[bytes] = []
    for frame in (
        "40 00 00 00 00 00 00 00",
        "41 02 04 00 00 00 00 00",
        "42 00 00 01 00 00 00 00",
        "43 02 00 00 00 00 00 00",
    ):
        out += lss(rig, frame)
    return out


def test_selective_switch_and_inquire_identity(rig: Rig) -> None:
    assert select_node_2(rig) == [h("44 00 00 00 00 00 00 00")]  # only node 2 answers
    assert lss(rig, "5A 00 00 00 00 00 00 00") == [h("5A 00 00 00 00 00 00 00")]
    assert lss(rig, "5B 00 00 00 00 00 00 00") == [h("5B 02 04 00 00 00 00 00")]
    assert lss(rig, "5C 00 00 00 00 00 00 00") == [h("5C 00 00 01 00 00 00 00")]
    assert lss(rig, "5D 00 00 00 00 00 00 00") == [h("5D 02 00 00 00 00 00 00")]
    assert lss(rig, "5E 00 00 00 00 00 00 00") == [h("5E 02 00 00 00 00 00 00")]


def test_configure_node_id_takes_effect_at_reset_communication(rig: Rig) -> None:
    select_node_2(rig)
    assert lss(rig, "11 0A 00 00 00 00 00 00") == [h("11 00 00 00 00 00 00 00")]  # success
    assert lss(rig, "5E 00 00 00 00 00 00 00") == [h("5E 02 00 00 00 00 00 00")]  # still 2
    assert lss(rig, WAITING) == []
    assert rig.send(0x000, "82 02") == [(0x70A, h("00"))]  # boot-up as node 10
    assert rig.sdo(10, "40 14 10 00 00 00 00 00") == h("43 14 10 00 8A 00 00 00")  # EMCY 0x8A
    assert rig.sdo(10, "40 18 10 04 00 00 00 00") == h("43 18 10 04 02 00 00 00")  # serial 2
    assert rig.send(0x602, "40 00 10 00 00 00 00 00") == []  # node 2 is gone
    assert rig.send(0x000, "81 00")[1] == (0x70A, h("00"))  # a reset node keeps it too
    rig.start()
    assert sorted(i for i, _ in rig.sync()) == [0x181, 0x183, 0x18A, 0x281, 0x283, 0x28A]


def test_configure_errors_and_bit_timing(rig: Rig) -> None:
    select_node_2(rig)
    assert lss(rig, "11 00 00 00 00 00 00 00") == [h("11 01 00 00 00 00 00 00")]  # 0: range
    assert lss(rig, "11 80 00 00 00 00 00 00") == [h("11 01 00 00 00 00 00 00")]  # 128
    assert lss(rig, "13 00 03 00 00 00 00 00") == [h("13 00 00 00 00 00 00 00")]  # 250 kbit/s
    assert lss(rig, "13 00 01 00 00 00 00 00") == [h("13 01 00 00 00 00 00 00")]  # 800: no
    assert lss(rig, "13 01 00 00 00 00 00 00") == [h("13 01 00 00 00 00 00 00")]  # table 1
    assert lss(rig, "15 64 00 00 00 00 00 00") == []  # activate bit timing: accepted, ignored
    # store configuration without a state directory: stored in memory only (success)
    assert lss(rig, "17 00 00 00 00 00 00 00") == [h("17 00 00 00 00 00 00 00")]
    c = rig.bank.counters
    assert c["lss_node_id_out_of_range"] == 2 and c["lss_bit_timing_unsupported"] == 2
    assert c["lss_activate_bit_timing_ignored"] == 1


def test_commands_in_the_wrong_state_are_ignored_and_counted(rig: Rig) -> None:
    for frame in ("11 0A 00 00 00 00 00 00", "17 00 00 00 00 00 00 00", "5E 00 00 00 00 00 00 00"):
        assert lss(rig, frame) == []  # waiting state: configure / store / inquire ignored
    assert rig.bank.counters["lss_wrong_state"] == 9  # three frames, three nodes
    assert lss(rig, "04 07 00 00 00 00 00 00") == []  # no such state
    assert lss(rig, "5E 00") == []  # short frame
    assert lss(rig, "99 00 00 00 00 00 00 00") == []
    c = rig.bank.counters
    assert (c["lss_rejected_mode"], c["lss_rejected_length"], c["lss_unknown_command"]) == (3, 3, 3)
    assert "handler_errors" not in c
    # a wrong address part restarts the selective switch
    assert lss(rig, "40 00 00 00 00 00 00 00") == []
    assert lss(rig, "41 99 00 00 00 00 00 00") == []
    assert lss(rig, "43 02 00 00 00 00 00 00") == []


def test_global_switch_and_identify_remote_slave(rig: Rig) -> None:
    assert lss(rig, CONFIGURATION) == []
    assert lss(rig, "5E 00 00 00 00 00 00 00") == [
        h("5E 01 00 00 00 00 00 00"),
        h("5E 02" + " 00" * 6),
        h("5E 03" + " 00" * 6),
    ]
    # identify remote slave: vendor, product, revision low/high, serial low/high: 2..3 answer
    out: list[bytes] = []
    for frame in (
        "46 00 00 00 00",
        "47 02 04 00 00",
        "48 00 00 00 00",
        "49 FF FF FF FF",
        "4A 02 00 00 00",
        "4B 05 00 00 00",
    ):
        out += lss(rig, frame + " 00 00 00")
    assert out == [h("4F 00 00 00 00 00 00 00")] * 2


def test_fast_scan_finds_the_lowest_serial(rig: Rig) -> None:
    assert lss(rig, "51 00 00 00 00 80 00 00") == [h("4F" + " 00" * 7)] * 3  # confirm: all
    identity = (0, 0x402, 0x10000, 1)
    for sub, value in enumerate(identity):  # the master's bit-by-bit scan, as CiA 305 runs it
        for bit in range(31, -1, -1):
            guess = value >> bit << bit  # the bits found so far
            frame = bytes([0x51]) + guess.to_bytes(4, "little") + bytes([bit, sub, sub])
            assert lss(rig, frame.hex()), (sub, bit)
        following = (sub + 1) & 3
        frame = bytes([0x51]) + value.to_bytes(4, "little") + bytes([0, sub, following])
        # the same vendor, product, revision: all three; the serial: node 1 alone
        assert len(lss(rig, frame.hex())) == (1 if sub == 3 else 3)
    # node 1 is in configuration state now: it alone answers inquire node-ID
    assert lss(rig, "5E 00 00 00 00 00 00 00") == [h("5E 01 00 00 00 00 00 00")]


def test_a_configured_and_stored_node_id_reroutes_every_service(rig: Rig) -> None:
    """LSS configure node-ID 0x11 + store, then NMT reset communication: node 2's SDO, NMT,
    guarding, RPDO and heartbeat are on 0x11's COB-IDs, its old ones are nobody's."""
    assert select_node_2(rig) == [h("44 00 00 00 00 00 00 00")]
    assert lss(rig, "11 11 00 00 00 00 00 00") == [h("11 00 00 00 00 00 00 00")]
    assert lss(rig, "17 00 00 00 00 00 00 00") == [h("17 00 00 00 00 00 00 00")]
    assert lss(rig, WAITING) == []
    assert rig.send(0x000, "82 02") == [(0x711, h("00"))]  # boot-up as node 0x11
    upload_1000 = "40 00 10 00 00 00 00 00"
    assert rig.send(0x611, upload_1000) == [(0x591, h("43 00 10 00 92 01 02 00"))]
    assert rig.send(0x602, upload_1000) == []  # the old ID's SDO server is gone
    assert rig.bank.counters["foreign"] == 1
    beats = sorted(i for i, _ in rig.run(0.1) if i >> 7 == 0x700 >> 7)
    assert beats == [0x701, 0x703, 0x711]  # 0x1017 = 100 ms on each node
    # the daemon's feedback (jitter, READY) follows: the heartbeat on the new ID
    assert rig.bank.feedback_keys == {(0x701, False), (0x703, False), (0x711, False)}
    # node guarding needs the producer heartbeat off (CiA 301)
    assert rig.sdo(0x11, "2B 17 10 00 00 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert rig.send(0x711, b"", is_remote=True) == [(0x711, h("7F"))]  # pre-operational, t 0
    assert rig.send(0x702, b"", is_remote=True) == []
    assert rig.bank.counters["rejected_remote_frame"] == 1
    assert rig.send(0x000, "02 02") == []  # NMT stop to the old ID: nobody
    assert rig.bank.counters["nmt_other_node"] == 1
    assert rig.send(0x000, "01 11") == []  # NMT start to the new ID
    assert rig.send(0x711, b"", is_remote=True) == [(0x711, h("85"))]  # operational, t 1
    assert rig.send(0x202, "06 00 00 00 00 00") == []  # RPDO1 of the old ID: foreign
    assert rig.bank.counters["foreign"] == 2
    assert rig.bank.drive_states()[2] is DriveState.SWITCH_ON_DISABLED
    assert rig.send(0x211, "06 00 00 00 00 00") == []  # RPDO1 of 0x11: shutdown
    assert rig.bank.drive_states()[2] is DriveState.READY_TO_SWITCH_ON
    assert rig.bank.counters["rx_rpdo"] == 1
