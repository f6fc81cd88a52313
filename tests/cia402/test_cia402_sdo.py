"""SDO server byte tables (CiA 301 7.2.4): expedited, segmented, every abort, bad input.

Each row is (client -> server data on 0x601, server -> client data on 0x581), written from
the standard's frame layouts: byte 0 command, bytes 1-2 index LE, byte 3 subindex, 4-7 data
or abort code LE.
"""

from __future__ import annotations

import pytest

from tests.cia402.cia402_rig import Rig, h

EXPEDITED = [
    # upload device type 0x1000 (UNSIGNED32): 0x43, 4 bytes
    ("40 00 10 00 00 00 00 00", "43 00 10 00 92 01 02 00"),
    # upload error register 0x1001 (UNSIGNED8): 0x4F, 1 byte
    ("40 01 10 00 00 00 00 00", "4F 01 10 00 00 00 00 00"),
    # upload producer heartbeat 0x1017 (UNSIGNED16) = 100 ms: 0x4B, 2 bytes
    ("40 17 10 00 00 00 00 00", "4B 17 10 00 64 00 00 00"),
    # download 0x1017 = 200 ms, 2 bytes size indicated (0x2B) -> 0x60
    ("2B 17 10 00 C8 00 00 00", "60 17 10 00 00 00 00 00"),
    ("40 17 10 00 00 00 00 00", "4B 17 10 00 C8 00 00 00"),
    # download without size indication (0x22): the object's size is taken
    ("22 17 10 00 2C 01 00 00", "60 17 10 00 00 00 00 00"),
    ("40 17 10 00 00 00 00 00", "4B 17 10 00 2C 01 00 00"),
    # identity 0x1018 sub 2 product code, sub 4 serial = node ID
    ("40 18 10 02 00 00 00 00", "43 18 10 02 02 04 00 00"),
    ("40 18 10 04 00 00 00 00", "43 18 10 04 01 00 00 00"),
    # SDO server COB-IDs 0x1200
    ("40 00 12 01 00 00 00 00", "43 00 12 01 01 06 00 00"),
    ("40 00 12 02 00 00 00 00", "43 00 12 02 81 05 00 00"),
    # TPDO1 COB-ID 0x40000181 (RTR not allowed), transmission type 1
    ("40 00 18 01 00 00 00 00", "43 00 18 01 81 01 00 40"),
    ("40 00 18 02 00 00 00 00", "4F 00 18 02 01 00 00 00"),
    # TPDO1 mapping: statusword 0x60410010, velocity actual 0x606C0020
    ("40 00 1A 01 00 00 00 00", "43 00 1A 01 10 00 41 60"),
    ("40 00 1A 02 00 00 00 00", "43 00 1A 02 20 00 6C 60"),
    # statusword in switch on disabled: 0x0240 (remote bit 9)
    ("40 41 60 00 00 00 00 00", "4B 41 60 00 40 02 00 00"),
    # modes of operation display: profile velocity (3); supported modes pp pv tq hm ip csp csv cst
    ("40 61 60 00 00 00 00 00", "4F 61 60 00 03 00 00 00"),
    ("40 02 65 00 00 00 00 00", "43 02 65 00 ED 03 00 00"),
    # a REAL32: current limit 10.0 A = 0x41200000
    ("40 01 20 00 00 00 00 00", "43 01 20 00 00 00 20 41"),
]


def test_expedited_table(rig: Rig) -> None:
    for request, answer in EXPEDITED:
        assert rig.sdo(1, request) == h(answer), request


def test_each_node_answers_on_its_own_ids(rig: Rig) -> None:
    assert rig.send(0x602, "40 18 10 04 00 00 00 00") == [(0x582, h("43 18 10 04 02 00 00 00"))]
    assert rig.send(0x603, "40 00 12 02 00 00 00 00") == [(0x583, h("43 00 12 02 83 05 00 00"))]


def test_segmented_upload_of_the_device_name(rig: Rig) -> None:
    name = b"omnid CiA 402 drive"  # 19 bytes: 7 + 7 + 5
    assert rig.sdo(1, "40 08 10 00 00 00 00 00") == h("41 08 10 00 13 00 00 00")
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == b"\x00" + name[:7]
    assert rig.sdo(1, "70 00 00 00 00 00 00 00") == b"\x10" + name[7:14]
    # last segment: toggle 0, n = 2 unused bytes, c = 1 -> 0x05
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == b"\x05" + name[14:] + b"\0\0"


def test_segmented_download(rig: Rig) -> None:
    # initiate, size indicated (0x21), 2 bytes; then one last segment with 5 unused bytes (0x0B)
    assert rig.sdo(1, "21 17 10 00 02 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert rig.sdo(1, "0B 2C 01 00 00 00 00 00") == h("20 00 00 00 00 00 00 00")
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 2C 01 00 00")


def test_segmented_download_of_several_segments_toggles(rig: Rig) -> None:
    # 4 bytes in two segments: 3 then 1 (toggle 0 then 1)
    assert rig.sdo(1, "21 05 10 00 04 00 00 00") == h("60 05 10 00 00 00 00 00")
    assert rig.sdo(1, "08 80 00 00 00 00 00 00") == h("20 00 00 00 00 00 00 00")
    assert rig.sdo(1, "1D 00 00 00 00 00 00 00") == h("30 00 00 00 00 00 00 00")
    assert rig.sdo(1, "40 05 10 00 00 00 00 00") == h("43 05 10 00 80 00 00 00")


ABORTS = [
    # object does not exist 0x06020000
    ("40 00 50 00 00 00 00 00", "80 00 50 00 00 00 02 06"),
    # subindex does not exist 0x06090011
    ("40 18 10 09 00 00 00 00", "80 18 10 09 11 00 09 06"),
    # write to a read-only object 0x06010002 (statusword)
    ("2B 41 60 00 00 00 00 00", "80 41 60 00 02 00 01 06"),
    # write to a const object 0x06010002 (device name)
    ("2F 08 10 00 41 00 00 00", "80 08 10 00 02 00 01 06"),
    # length too high 0x06070012: 4 bytes to an UNSIGNED16
    ("23 17 10 00 C8 00 00 00", "80 17 10 00 12 00 07 06"),
    # length too low 0x06070013: 1 byte to an UNSIGNED16
    ("2F 17 10 00 C8 00 00 00", "80 17 10 00 13 00 07 06"),
    # value range 0x06090030: mode of operation 5 is not supported
    ("2F 60 60 00 05 00 00 00", "80 60 60 00 30 00 09 06"),
    # value too high 0x06090031: sync counter overflow 241 (limit 240)
    ("2F 19 10 00 F1 00 00 00", "80 19 10 00 31 00 09 06"),
    # value too low 0x06090032: profile acceleration 0
    ("23 83 60 00 00 00 00 00", "80 83 60 00 32 00 09 06"),
    # device state 0x08000022: mapping of a valid PDO
    ("2F 00 1A 00 00 00 00 00", "80 00 1A 00 22 00 00 08"),
    # unknown command specifier 0x05040001 (ccs 7); block transfers: test_cia402_sdo_block.py
    ("E0 00 10 00 00 00 00 00", "80 00 10 00 01 00 04 05"),
    # an upload segment with no transfer in progress
    ("60 00 00 00 00 00 00 00", "80 00 00 00 01 00 04 05"),
    # clearing the error history with a value other than 0
    ("2F 03 10 00 01 00 00 00", "80 03 10 00 30 00 09 06"),
    # store and restore with a wrong signature 0x08000020
    ("23 10 10 01 00 00 00 00", "80 10 10 01 20 00 00 08"),
    ("23 11 10 01 00 00 00 00", "80 11 10 01 20 00 00 08"),
]


@pytest.mark.parametrize(("request_hex", "answer_hex"), ABORTS)
def test_abort_table(rig: Rig, request_hex: str, answer_hex: str) -> None:
    assert rig.sdo(1, request_hex) == h(answer_hex)


def test_toggle_bit_error_aborts(rig: Rig) -> None:
    assert rig.sdo(1, "40 08 10 00 00 00 00 00") == h("41 08 10 00 13 00 00 00")
    assert rig.sdo(1, "70 00 00 00 00 00 00 00") == h("80 08 10 00 00 00 03 05")
    # the transfer is gone: a further segment request is refused
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == h("80 00 00 00 01 00 04 05")


def test_length_mismatch_of_a_segmented_download(rig: Rig) -> None:
    assert rig.sdo(1, "21 17 10 00 03 00 00 00") == h("60 17 10 00 00 00 00 00")
    assert rig.sdo(1, "0B 2C 01 00 00 00 00 00") == h("80 17 10 00 10 00 07 06")


def test_abandoned_transfer_times_out(rig: Rig) -> None:
    assert rig.sdo(1, "40 08 10 00 00 00 00 00") == h("41 08 10 00 13 00 00 00")
    sent = rig.run(0.9)
    assert (0x581, h("80 08 10 00 00 00 04 05")) not in sent
    sent = rig.run(0.2)
    assert sent.count((0x581, h("80 08 10 00 00 00 04 05"))) == 1
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_client_abort_ends_a_transfer_silently(rig: Rig) -> None:
    assert rig.sdo(1, "40 08 10 00 00 00 00 00") == h("41 08 10 00 13 00 00 00")
    assert rig.send(0x601, "80 08 10 00 00 00 04 05") == []
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == h("80 00 00 00 01 00 04 05")


@pytest.mark.parametrize(
    ("data", "answer"),
    [
        ("", "80 00 00 00 01 00 04 05"),
        ("40 18", "80 00 00 00 01 00 04 05"),  # index incomplete: 0
        ("40 18 10", "80 18 10 00 01 00 04 05"),
        ("40 18 10 01 00 00 00", "80 18 10 01 01 00 04 05"),
    ],
)
def test_short_frames_get_an_abort(rig: Rig, data: str, answer: str) -> None:
    assert rig.sdo(1, data) == h(answer)


def test_store_and_restore(rig: Rig) -> None:
    assert rig.sdo(1, "2B 17 10 00 F4 01 00 00") == h("60 17 10 00 00 00 00 00")
    # "save" = 73 61 76 65
    assert rig.sdo(1, "23 10 10 01 73 61 76 65") == h("60 10 10 01 00 00 00 00")
    assert rig.sdo(1, "2B 17 10 00 C8 00 00 00") == h("60 17 10 00 00 00 00 00")
    # reset communication: the saved 500 ms comes back, not the EDS default
    assert rig.send(0x000, "82 01") == [(0x701, h("00"))]
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 F4 01 00 00")
    # "load" = 6C 6F 61 64: defaults after the next reset
    assert rig.sdo(1, "23 11 10 01 6C 6F 61 64") == h("60 11 10 01 00 00 00 00")
    assert rig.send(0x000, "81 01") == [(0x701, h("00"))]
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")
    # store/restore read as "saves on command"
    assert rig.sdo(1, "40 10 10 01 00 00 00 00") == h("43 10 10 01 01 00 00 00")


def test_sdo_flood_of_random_frames_never_crashes(rig: Rig) -> None:
    import random

    rng = random.Random(7)
    for _ in range(3000):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
        for can_id, answer in rig.send(0x601, data):
            assert can_id == 0x581 or can_id in (0x081, 0x701)
            assert len(answer) == 8
    assert rig.bank.counters.get("handler_errors", 0) == 0
    assert rig.sdo(1, "40 00 10 00 00 00 00 00") == h("43 00 10 00 92 01 02 00")


def test_segmented_download_to_a_domain_stops_at_4096_bytes(rig: Rig) -> None:
    # 0x2005 (DOMAIN), no size indicated (0x20): 585 full segments are 4095 bytes, the 586th
    # would make 4102: length too high 0x06070012, with the transfer's address
    assert rig.sdo(1, "20 05 20 00 00 00 00 00") == h("60 05 20 00 00 00 00 00")
    for k in range(585):
        toggle = k & 1
        assert rig.sdo(1, f"{toggle << 4:02X} 41 41 41 41 41 41 41")[0] == 0x20 | toggle << 4
    assert rig.sdo(1, "10 41 41 41 41 41 41 41") == h("80 05 20 00 12 00 07 06")
    # the server takes the next transfer
    assert rig.sdo(1, "21 05 20 00 05 00 00 00") == h("60 05 20 00 00 00 00 00")
    assert rig.sdo(1, "05 68 65 6C 6C 6F 00 00") == h("20 00 00 00 00 00 00 00")
    assert rig.sdo(1, "40 05 20 00 00 00 00 00") == h("41 05 20 00 05 00 00 00")
