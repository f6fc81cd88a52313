"""Several clients at once: each sees the bus and the others' frames; a stalled one is dropped."""

from __future__ import annotations

import time

import can

from tests.socketcand.socketcand_harness import RawClient, collect, served, wait_for_id


def test_two_clients_both_see_the_bus_and_each_others_frames(channel: str) -> None:
    with served(channel) as s, s.client() as a, s.client() as b:
        a.send(can.Message(arbitration_id=0x123, data=b"\x01\xf1", is_extended_id=False))
        a.send(can.Message(arbitration_id=0x1AAAAAAA, data=b"", is_extended_id=True))
        got_b = collect(b, 0.5)
        got_a = collect(a, 0.5)
        with can.Bus(interface="virtual", channel=channel) as host:
            b.send(can.Message(arbitration_id=0x321, data=b"\xaa", is_extended_id=False))
            on_host = wait_for_id(host, 0x321)
    from_a = [m for m in got_b if m.arbitration_id in (0x123, 0x1AAAAAAA)]
    assert [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in from_a] == [
        (0x123, b"\x01\xf1", False),
        (0x1AAAAAAA, b"", True),
    ]
    assert not [m for m in got_a if m.arbitration_id in (0x123, 0x1AAAAAAA)]  # no echo to self
    assert sum(m.arbitration_id == 0x181 for m in got_a) > 300
    assert sum(m.arbitration_id == 0x181 for m in got_b) > 300
    assert bytes(on_host.data) == b"\xaa"


def _feedback(msgs: list[can.Message]) -> int:
    return sum(m.arbitration_id == 0x181 for m in msgs)


def _drain(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (msg := bus.recv(0.0)) is not None:
        out.append(msg)
    return out


def test_stalled_client_is_dropped_while_another_keeps_its_rate(channel: str) -> None:
    """The reader gets what node 1 sends (counted on the bus itself, so a slow machine that
    makes the daemon send fewer frames changes the figures, not the outcome)."""
    with (
        served(channel, queue_frames=256) as s,
        s.client() as reader,
        can.Bus(interface="virtual", channel=channel) as tap,
    ):
        with RawClient(s.port, rcvbuf=4096) as stalled:
            stalled.handshake(channel)
            deadline = time.monotonic() + 20
            got, sent = [], []
            _drain(tap)
            while s.counters()["clients_dropped"] == 0 and time.monotonic() < deadline:
                got.append(_feedback(collect(reader, 0.5)))
                sent.append(_feedback(_drain(tap)))
            assert s.counters()["clients_dropped"] == 1
            assert stalled.closed_by_server()
            after = _feedback(collect(reader, 1.0))
            sent_after = _feedback(_drain(tap))
        assert s.counters()["clients"] == 1
    assert len(got) >= 2  # the stalled client was held for a while, not dropped at once
    # frames in flight over TCP move a few between windows; none is lost
    assert sum(got[1:]) >= sum(sent[1:]) - 50, (got, sent)
    assert after >= sent_after - 50, (after, sent_after)
    assert min(sent[1:]) > 100 and sent_after > 200  # node 1 did send feedback (1000/s nominal)


def test_client_that_keeps_reading_loses_no_frame(channel: str) -> None:
    with (
        served(channel) as s,
        s.client() as a,
        s.client() as b,
        can.Bus(interface="virtual", channel=channel) as host,
    ):
        for i in range(500):
            host.send(
                can.Message(
                    arbitration_id=0x300, data=i.to_bytes(2, "little"), is_extended_id=False
                )
            )
            if i % 50 == 0:
                time.sleep(0.01)
        got = [collect(bus, 1.0) for bus in (a, b)]
    for msgs in got:
        seq = [int.from_bytes(m.data, "little") for m in msgs if m.arbitration_id == 0x300]
        assert seq == list(range(500))
    assert s.counters()["clients_dropped"] == 0
