"""SDO block transfer byte tables (CiA 301 7.2.4.3.9-7.2.4.3.17), both ways, and every abort.

Frames are written from the standard's layouts. Block upload: client ``A4`` (ccs 5, cc, cs 0)
index sub blksize pst; server ``C6`` (scs 6, sc, s) size; client start ``A3``; segments
``c << 7 | seqno`` + 7 bytes; client ack ``A2`` ackseq blksize; server end ``C1 | n << 2`` CRC;
client end ``A1``. Block download: client ``C6`` (ccs 6, cc, s) size; server ``A4`` (scs 5, sc)
blksize; segments; server ack ``A2`` ackseq blksize; client end ``C1 | n << 2`` CRC; server
``A1``. CRC-16/CCITT (0x1021, init 0) over the data without padding.
"""

from __future__ import annotations

import pytest

from omnid.nodes.cia402 import Cia402Params
from tests.cia402.cia402_rig import Frame, Rig, h

NAME = b"omnid CiA 402 drive"  # 0x1008, 19 bytes: 7 + 7 + 5


def crc_ccitt(data: bytes) -> int:
    """CRC-16/CCITT bit by bit, as CiA 301 defines it (x^16 + x^12 + x^5 + 1, init 0)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = (crc << 1 ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_values_used_below() -> None:
    assert crc_ccitt(b"123456789") == 0x31C3  # the CRC-16/XMODEM check value
    assert crc_ccitt(NAME) == 0x8ABE
    assert crc_ccitt(b"0123456789") == 0x9C58


def answers(rig: Rig, request: str, node: int = 1) -> list[bytes]:
    """All the server's frames in answer to one request."""
    return [d for i, d in rig.send(0x600 + node, request) if i == 0x580 + node]


# --- upload ---------------------------------------------------------------------------------


def test_block_upload_of_the_device_name_with_crc(rig: Rig) -> None:
    assert answers(rig, "A4 08 10 00 7F 00 00 00") == [h("C6 08 10 00 13 00 00 00")]
    assert answers(rig, "A3 00 00 00 00 00 00 00") == [
        b"\x01" + NAME[0:7],
        b"\x02" + NAME[7:14],
        b"\x83" + NAME[14:] + b"\0\0",  # c = 1, seqno 3
    ]
    # n = 2 unused bytes in the last segment: C1 | 2 << 2 = C9; CRC 0x8ABE LE
    assert answers(rig, "A2 03 7F 00 00 00 00 00") == [h("C9 BE 8A 00 00 00 00 00")]
    assert answers(rig, "A1 00 00 00 00 00 00 00") == []
    # done: a further ack belongs to no transfer
    assert rig.sdo(1, "A2 03 7F 00 00 00 00 00") == h("80 00 00 00 01 00 04 05")
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_block_upload_without_crc_and_in_sub_blocks_of_two(rig: Rig) -> None:
    # cc = 0 (A0): the server answers sc = 0 (C2) and sends no CRC (0)
    assert answers(rig, "A0 08 10 00 02 00 00 00") == [h("C2 08 10 00 13 00 00 00")]
    assert answers(rig, "A3 00 00 00 00 00 00 00") == [b"\x01" + NAME[:7], b"\x02" + NAME[7:14]]
    assert answers(rig, "A2 02 02 00 00 00 00 00") == [b"\x81" + NAME[14:] + b"\0\0"]
    assert answers(rig, "A2 01 02 00 00 00 00 00") == [h("C9 00 00 00 00 00 00 00")]
    assert answers(rig, "A1 00 00 00 00 00 00 00") == []


def test_block_upload_resends_from_the_first_segment_not_acknowledged(rig: Rig) -> None:
    assert answers(rig, "A4 08 10 00 7F 00 00 00") == [h("C6 08 10 00 13 00 00 00")]
    assert len(answers(rig, "A3 00 00 00 00 00 00 00")) == 3
    # the client took segment 1 only and asks for blocks of 127 again: 2 and 3 come back as 1, 2
    assert answers(rig, "A2 01 7F 00 00 00 00 00") == [
        b"\x01" + NAME[7:14],
        b"\x82" + NAME[14:] + b"\0\0",
    ]
    assert (
        answers(rig, "A2 00 7F 00 00 00 00 00")
        == [  # nothing taken: the same again
            b"\x01" + NAME[7:14],
            b"\x82" + NAME[14:] + b"\0\0",
        ]
    )
    assert answers(rig, "A2 02 7F 00 00 00 00 00") == [h("C9 BE 8A 00 00 00 00 00")]


def test_block_upload_of_an_empty_domain(rig: Rig) -> None:
    assert answers(rig, "A4 05 20 00 7F 00 00 00") == [h("C6 05 20 00 00 00 00 00")]
    assert answers(rig, "A3 00 00 00 00 00 00 00") == [h("81 00 00 00 00 00 00 00")]
    # n = 7: C1 | 7 << 2 = DD; CRC of nothing = 0
    assert answers(rig, "A2 01 7F 00 00 00 00 00") == [h("DD 00 00 00 00 00 00 00")]


def test_protocol_switch_threshold(rig: Rig) -> None:
    # pst 20 >= 19 bytes: the server answers with a segmented upload instead
    assert rig.sdo(1, "A4 08 10 00 7F 14 00 00") == h("41 08 10 00 13 00 00 00")
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == b"\x00" + NAME[:7]
    # pst 4 >= 2 bytes of 0x1017: expedited
    assert rig.sdo(1, "A4 17 10 00 7F 04 00 00") == h("4B 17 10 00 64 00 00 00")
    # pst 18 < 19: block upload
    assert rig.sdo(1, "A4 08 10 00 7F 12 00 00") == h("C6 08 10 00 13 00 00 00")


# --- download -------------------------------------------------------------------------------


def test_block_download_of_a_domain_with_crc(rig: Rig) -> None:
    assert answers(rig, "C6 05 20 00 0A 00 00 00") == [h("A4 05 20 00 7F 00 00 00")]
    assert answers(rig, "01 30 31 32 33 34 35 36") == []
    # c = 1, seqno 2: the sub-block ends; ackseq 2, next blksize 127
    assert answers(rig, "82 37 38 39 00 00 00 00") == [h("A2 02 7F 00 00 00 00 00")]
    # n = 4 unused: C1 | 4 << 2 = D1; CRC 0x9C58 LE
    assert answers(rig, "D1 58 9C 00 00 00 00 00") == [h("A1 00 00 00 00 00 00 00")]
    assert rig.sdo(1, "40 05 20 00 00 00 00 00") == h("41 05 20 00 0A 00 00 00")
    assert rig.sdo(1, "60 00 00 00 00 00 00 00") == h("00 30 31 32 33 34 35 36")
    assert rig.sdo(1, "70 00 00 00 00 00 00 00") == h("19 37 38 39 00 00 00 00")


def test_block_download_of_a_uint16_without_size_or_crc(rig: Rig) -> None:
    # C0: no CRC, no size; 0x1017 = 500 ms in one segment with 5 unused bytes (C1 | 5 << 2 = D5)
    assert answers(rig, "C0 17 10 00 00 00 00 00") == [h("A0 17 10 00 7F 00 00 00")]
    assert answers(rig, "81 F4 01 00 00 00 00 00") == [h("A2 01 7F 00 00 00 00 00")]
    assert answers(rig, "D5 00 00 00 00 00 00 00") == [h("A1 00 00 00 00 00 00 00")]
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 F4 01 00 00")


def test_block_download_in_the_servers_block_size() -> None:
    rig = Rig(params=Cia402Params(sdo_block_size=2))
    rig.boot()
    assert answers(rig, "C6 05 20 00 0A 00 00 00") == [h("A4 05 20 00 02 00 00 00")]
    assert answers(rig, "01 30 31 32 33 34 35 36") == []
    assert answers(rig, "02 37 38 39 40 41 42 43") == [h("A2 02 02 00 00 00 00 00")]
    # seqno 3 is beyond blksize 2: invalid sequence number
    assert answers(rig, "83 44 00 00 00 00 00 00") == [h("80 05 20 00 03 00 04 05")]


def test_block_download_recovers_a_lost_segment(rig: Rig) -> None:
    assert answers(rig, "C6 05 20 00 0A 00 00 00") == [h("A4 05 20 00 7F 00 00 00")]
    assert answers(rig, "01 30 31 32 33 34 35 36") == []
    # segment 2 (c = 1) lost, then a stray seqno 3 with c = 1: dropped, ack of what was taken
    assert answers(rig, "83 37 38 39 00 00 00 00") == [h("A2 01 7F 00 00 00 00 00")]
    # the client resends from the first segment not acknowledged, numbered from 1
    assert answers(rig, "81 37 38 39 00 00 00 00") == [h("A2 01 7F 00 00 00 00 00")]
    assert answers(rig, "D1 58 9C 00 00 00 00 00") == [h("A1 00 00 00 00 00 00 00")]
    assert rig.sdo(1, "40 05 20 00 00 00 00 00") == h("41 05 20 00 0A 00 00 00")


def test_block_download_to_a_const_object_is_refused(rig: Rig) -> None:
    assert rig.sdo(1, "C6 08 10 00 13 00 00 00") == h("80 08 10 00 02 00 01 06")


# --- errors ---------------------------------------------------------------------------------

BLOCK_ABORTS = [
    # blksize 0 and 128 in the initiate upload: invalid block size 0x05040002
    (["A4 08 10 00 00 00 00 00"], "80 08 10 00 02 00 04 05"),
    (["A4 08 10 00 80 00 00 00"], "80 08 10 00 02 00 04 05"),
    # blksize 0 in an acknowledgement
    (["A4 08 10 00 7F 00 00 00", "A3 00 00 00 00 00 00 00", "A2 03 00 00 00 00 00 00"],
     "80 08 10 00 02 00 04 05"),
    # ackseq 4 of a sub-block of 3 segments: invalid sequence number 0x05040003
    (["A4 08 10 00 7F 00 00 00", "A3 00 00 00 00 00 00 00", "A2 04 7F 00 00 00 00 00"],
     "80 08 10 00 03 00 04 05"),
    # seqno 0 in a download sub-block
    (["C6 05 20 00 0A 00 00 00", "00 30 31 32 33 34 35 36"], "80 05 20 00 03 00 04 05"),
    # wrong CRC in the end request: CRC error 0x05040004
    (["C6 05 20 00 0A 00 00 00", "01 30 31 32 33 34 35 36", "82 37 38 39 00 00 00 00",
      "D1 59 9C 00 00 00 00 00"], "80 05 20 00 04 00 04 05"),
    # 9 bytes where 10 were indicated: 0x06070010
    (["C6 05 20 00 0A 00 00 00", "01 30 31 32 33 34 35 36", "82 37 38 00 00 00 00 00",
      "D5 00 00 00 00 00 00 00"], "80 05 20 00 10 00 07 06"),
    # more than the 4096 bytes a domain takes, and 4 bytes for a UINT16
    (["C6 05 20 00 01 10 00 00"], "80 05 20 00 12 00 07 06"),
    (["C6 17 10 00 04 00 00 00"], "80 17 10 00 12 00 07 06"),
    (["C6 17 10 00 01 00 00 00"], "80 17 10 00 13 00 07 06"),
    # sub-commands without their transfer: 0x05040001, no address
    (["A3 00 00 00 00 00 00 00"], "80 00 00 00 01 00 04 05"),
    (["C1 00 00 00 00 00 00 00"], "80 00 00 00 01 00 04 05"),
    # a start where an ack is due
    (["A4 08 10 00 7F 00 00 00", "A3 00 00 00 00 00 00 00", "A3 00 00 00 00 00 00 00"],
     "80 08 10 00 01 00 04 05"),
    # block upload of an object that does not exist
    (["A4 00 50 00 7F 00 00 00"], "80 00 50 00 00 00 02 06"),
]  # fmt: skip


@pytest.mark.parametrize(("requests", "abort"), BLOCK_ABORTS)
def test_block_abort_table(rig: Rig, requests: list[str], abort: str) -> None:
    sent: list[bytes] = []
    for request in requests:
        sent = answers(rig, request)
    assert sent == [h(abort)]
    # the transfer is over and the server serves the next request
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_a_bad_crc_leaves_the_object_unchanged(rig: Rig) -> None:
    for request in ["C6 05 20 00 0A 00 00 00", "01 30 31 32 33 34 35 36"]:
        answers(rig, request)
    answers(rig, "82 37 38 39 00 00 00 00")
    assert answers(rig, "D1 00 00 00 00 00 00 00") == [h("80 05 20 00 04 00 04 05")]
    assert rig.sdo(1, "40 05 20 00 00 00 00 00") == h("41 05 20 00 00 00 00 00")


def timeout_aborts(frames: list[Frame], abort: str) -> int:
    return frames.count((0x581, h(abort)))


def test_block_download_abandoned_halfway_times_out(rig: Rig) -> None:
    answers(rig, "C6 05 20 00 0A 00 00 00")
    answers(rig, "01 30 31 32 33 34 35 36")
    assert timeout_aborts(rig.run(0.9), "80 05 20 00 00 00 04 05") == 0
    assert timeout_aborts(rig.run(0.2), "80 05 20 00 00 00 04 05") == 1
    assert timeout_aborts(rig.run(1.5), "80 05 20 00 00 00 04 05") == 0
    # usable after: a late segment is no transfer's (here ccs 0), then a new block download
    assert rig.sdo(1, "01 30 31 32 33 34 35 36") == h("80 00 00 00 01 00 04 05")
    assert answers(rig, "C2 17 10 00 02 00 00 00") == [h("A0 17 10 00 7F 00 00 00")]
    assert answers(rig, "81 C8 00 00 00 00 00 00") == [h("A2 01 7F 00 00 00 00 00")]
    assert answers(rig, "D5 00 00 00 00 00 00 00") == [h("A1 00 00 00 00 00 00 00")]
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 C8 00 00 00")


def test_block_upload_abandoned_before_the_ack_times_out(rig: Rig) -> None:
    answers(rig, "A4 08 10 00 7F 00 00 00")
    answers(rig, "A3 00 00 00 00 00 00 00")
    assert timeout_aborts(rig.run(1.1), "80 08 10 00 00 00 04 05") == 1
    assert rig.sdo(1, "40 17 10 00 00 00 00 00") == h("4B 17 10 00 64 00 00 00")


def test_client_abort_inside_a_sub_block(rig: Rig) -> None:
    answers(rig, "C6 05 20 00 0A 00 00 00")
    answers(rig, "01 30 31 32 33 34 35 36")
    assert answers(rig, "80 05 20 00 00 00 04 05") == []  # client abort: silence
    assert rig.sdo(1, "01 30 31 32 33 34 35 36") == h("80 00 00 00 01 00 04 05")
    assert rig.run(1.5).count((0x581, h("80 05 20 00 00 00 04 05"))) == 0
