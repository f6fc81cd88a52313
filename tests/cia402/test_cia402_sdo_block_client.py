"""SDO block transfers with the ``canopen`` library as the client (``block_transfer=True``).

Two ways: on a network whose "bus" hands each frame straight to a bank (so a test can lose or
corrupt one frame of the transfer and watch the library's retransmission and CRC check meet
the server's), and against the emulator in lockstep on a virtual bus, as a master uses it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest

canopen = pytest.importorskip("canopen")

from canopen import RemoteNode  # noqa: E402
from canopen.sdo import SdoAbortedError, SdoCommunicationError  # noqa: E402

from omnid.testing import Emulator  # noqa: E402
from tests.cia402.canopen_master import EDS, Master  # noqa: E402
from tests.cia402.cia402_rig import Rig  # noqa: E402

NAME = "omnid CiA 402 drive"
#: 1000 bytes: 143 segments, a sub-block of 127 then one of 16 (the last segment holds 6)
DATA = bytes(range(256)) * 3 + bytes(range(232))

#: (direction "tx" client -> server or "rx", COB-ID, data) -> data to deliver, or None to lose it
Tamper = Callable[[str, int, bytes], bytes | None]


class BankNetwork(canopen.Network):  # type: ignore[misc]
    """A canopen network whose bus is a rig's bank: a frame sent is handled, answers arrive."""

    def __init__(self, rig: Rig) -> None:
        super().__init__()
        self.rig = rig
        self.tamper: Tamper = lambda _direction, _can_id, data: data
        self.sent: list[tuple[int, bytes]] = []  #: what the library sent

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        self.sent.append((can_id, bytes(data)))
        frame = self.tamper("tx", can_id, bytes(data))
        if frame is None:
            return
        for answer_id, answer in self.rig.send(can_id, frame):
            delivered = self.tamper("rx", answer_id, answer)
            if delivered is not None:
                self.notify(answer_id, delivered, 0.0)


class Once:
    """A tamper that changes (or loses) the first frame of ``direction`` that ``pick`` selects."""

    def __init__(
        self, direction: str, pick: Callable[[bytes], bool], change: Callable[[bytes], bytes | None]
    ) -> None:
        self.direction, self.pick, self.change = direction, pick, change
        self.done = False

    def __call__(self, direction: str, _can_id: int, data: bytes) -> bytes | None:
        if direction == self.direction and not self.done and self.pick(data):
            self.done = True
            return self.change(data)
        return data


@pytest.fixture
def net(rig: Rig) -> BankNetwork:
    return BankNetwork(rig)


@pytest.fixture
def node(net: BankNetwork) -> RemoteNode:
    node: RemoteNode = net.add_node(1, str(EDS))
    return node


def block_read(node: RemoteNode, index: int, sub: int = 0, crc: bool = True) -> bytes:
    with node.sdo.open(index, sub, "rb", block_transfer=True, request_crc_support=crc) as fp:
        return bytes(fp.read())


def block_write(node: RemoteNode, index: int, data: bytes, crc: bool = True) -> None:
    size = len(data)
    with node.sdo.open(
        index, 0, "wb", size=size, block_transfer=True, request_crc_support=crc
    ) as fp:
        fp.write(data)


def test_block_upload_of_the_device_name(node: RemoteNode, rig: Rig) -> None:
    assert block_read(node, 0x1008) == NAME.encode()
    assert block_read(node, 0x1008, crc=False) == NAME.encode()
    assert block_read(node, 0x1017) == (100).to_bytes(2, "little")
    # the library's end response closes the transfer: no timeout abort follows
    assert all(d[0] != 0x80 for i, d in rig.run(1.5) if i == 0x581)


def test_block_download_and_upload_of_a_domain_in_two_sub_blocks(
    node: RemoteNode, rig: Rig
) -> None:
    block_write(node, 0x2005, DATA)
    assert block_read(node, 0x2005) == DATA
    assert node.sdo.upload(0x2005, 0) == DATA  # and segmented
    block_write(node, 0x2005, b"short", crc=False)
    assert block_read(node, 0x2005, crc=False) == b"short"
    assert rig.bank.counters["sdo_aborts"] == 0


def test_a_domain_takes_4096_bytes_and_no_more(node: RemoteNode) -> None:
    block_write(node, 0x2005, bytes(range(256)) * 16)
    assert block_read(node, 0x2005) == bytes(range(256)) * 16
    with pytest.raises(SdoAbortedError) as err:
        block_write(node, 0x2005, bytes(4097))
    assert err.value.code == 0x06070012


def test_block_download_of_a_uint16(node: RemoteNode) -> None:
    block_write(node, 0x1017, (250).to_bytes(2, "little"))
    assert node.sdo[0x1017].raw == 250


def test_block_download_of_a_const_object_is_refused(node: RemoteNode) -> None:
    with pytest.raises(SdoAbortedError) as err:
        block_write(node, 0x1008, b"renamed")
    assert err.value.code == 0x06010002


def is_segment(seqno: int) -> Callable[[bytes], bool]:
    return lambda data: data[0] & 0x7F == seqno


def test_a_lost_download_segment_is_sent_again(
    net: BankNetwork, node: RemoteNode, rig: Rig
) -> None:
    # the server drops segments 6..127 after the lost 5th and acknowledges 4; the library resends
    # 5..131 as a sub-block of 127, then the last 12
    net.tamper = lose = Once("tx", is_segment(5), lambda _data: None)
    block_write(node, 0x2005, DATA)
    assert lose.done
    acks = [d for i, d in rig.log if i == 0x581 and d[0] == 0xA2]
    assert acks == [
        bytes.fromhex(a) for a in ("A2047F0000000000", "A27F7F0000000000", "A20C7F0000000000")
    ]
    net.tamper = lambda _d, _i, data: data
    assert node.sdo.upload(0x2005, 0) == DATA


def test_a_lost_upload_segment_is_sent_again(net: BankNetwork, node: RemoteNode) -> None:
    block_write(node, 0x2005, DATA)
    net.tamper = lose = Once("rx", is_segment(5), lambda _data: None)
    assert block_read(node, 0x2005) == DATA
    assert lose.done
    # the library acknowledged 4, the server sent 127 from the 5th, then the last 12
    acks = [d[:3].hex() for i, d in net.sent if i == 0x601 and d[0] == 0xA2]
    assert acks == ["a2047f", "a27f7f", "a20c7f"]


def corrupt(data: bytes) -> bytes:
    return data[:1] + bytes([data[1] ^ 0xFF]) + data[2:]


def test_a_corrupted_download_fails_the_servers_crc(net: BankNetwork, node: RemoteNode) -> None:
    block_write(node, 0x2005, b"kept")
    net.tamper = Once("tx", is_segment(3), corrupt)
    with pytest.raises(SdoAbortedError) as err:
        block_write(node, 0x2005, DATA)
    assert err.value.code == 0x05040004
    net.tamper = lambda _d, _i, data: data
    assert block_read(node, 0x2005) == b"kept"


def test_a_corrupted_upload_fails_the_librarys_crc(net: BankNetwork, node: RemoteNode) -> None:
    block_write(node, 0x2005, DATA)
    net.tamper = Once("rx", is_segment(3), corrupt)
    with pytest.raises(SdoCommunicationError, match="CRC"):
        block_read(node, 0x2005)
    assert net.sent[-1] == (0x601, bytes.fromhex("80 00 00 00 04 00 04 05"))  # its abort
    net.tamper = lambda _d, _i, data: data
    assert block_read(node, 0x2005) == DATA


# --- through the daemon -----------------------------------------------------------------------


@pytest.fixture
def master(omnid_emulator) -> Iterator[Master]:
    emu: Emulator = omnid_emulator(profile="cia402")
    m = Master(emu.bus_kwargs)
    try:
        yield m
    finally:
        m.close()


def test_block_transfers_through_the_emulator(master: Master) -> None:
    node = master.nodes[1]
    assert block_read(node, 0x1008) == NAME.encode()
    block_write(node, 0x2005, DATA)
    assert block_read(node, 0x2005) == DATA
    assert node.sdo.upload(0x2005, 0) == DATA
    with node.sdo.open(0x1008, 0, "rt", block_transfer=True) as text:
        assert text.read() == NAME
