"""Malformed input costs at most one connection: each gets an error, the server keeps serving."""

from __future__ import annotations

import gc
import os

import can
import pytest

from tests.socketcand.socketcand_harness import RawClient, served, wait_for_id

BAD_COMMANDS = [
    (b"< frobnicate >", b"< error unknown command >"),
    (b"< send 12G 0 >", b"< error bad CAN ID '12G': 1-3 hex digits, or 8 for an extended ID >"),
    (b"< send 123 1 zz >", b"< error bad data byte 'zz': 1-2 hex digits >"),
    (b"< send 123 9 1 2 3 4 5 6 7 8 9 >", b"< error bad DLC '9': 0-8 >"),
    (b"< send 800 0 >", b"< error CAN ID 800 out of range (max 7FF) >"),
    (b"< send 20000000 0 >", b"< error CAN ID 20000000 out of range (max 1FFFFFFF) >"),
    (b"< send 123 2 1 >", b"< error DLC 2 but 1 data byte(s) >"),
    (b"< send 123 1 100 >", b"< error bad data byte '100': 1-2 hex digits >"),
    (b"< send >", b"< error missing CAN ID >"),
    (b"< >", b"< error empty element >"),
    (b"< send 123 \x01 >", b"< error control characters in the element >"),
    (b"< send 123 0 \xff >", b"< error not ASCII >"),
    (b"< send 123 0 < echo >", b"< error unterminated element before the next one >"),
    (b"junk< echo >", b"< error garbage outside elements skipped >"),
    (b"< open vcan0 >", b"< error a bus is already open >"),
    (b"< controlmode >", b"< error controlmode not supported >"),
    (b"< isotpconf 1 2 0 0 0 >", b"< error isotpconf not supported >"),
    (b"< subscribe 0 0 181 >", b"< error subscribe needs BCM mode (bcmmode) >"),
    (b"< echo extra >", b"< error echo takes 0 argument(s), got 1 >"),
]


@pytest.mark.parametrize(("line", "answer"), BAD_COMMANDS)
def test_each_malformed_command_gets_an_error_and_the_connection_stays(
    channel: str, line: bytes, answer: bytes
) -> None:
    with served(channel) as s, RawClient(s.port) as raw:
        raw.handshake(channel)
        raw.send(line)
        raw.expect(answer)
        raw.send(b"< echo >")
        raw.expect(b"< echo >")  # (the "< echo >" inside a line answers first)
        raw.send(b"< send 123 2 1 f1 >")
        with can.Bus(interface="virtual", channel=channel) as host:
            raw.send(b"< send 124 1 2 >")
            assert bytes(wait_for_id(host, 0x124).data) == b"\x02"


def test_garbage_and_huge_lines_cost_nothing_but_errors(channel: str) -> None:
    with served(channel, max_line_bytes=512) as s, RawClient(s.port) as raw, s.client() as other:
        raw.handshake(channel)
        raw.send(b"<" + b"a" * 1_000_000 + b">")  # a 1 MB line
        raw.expect(b"< error line too long (max 512 bytes) >")
        raw.send(bytes(b for b in os.urandom(100_000) if b not in b"<>"))  # binary garbage
        raw.expect(b"< error garbage outside elements skipped >")  # once for the whole run
        raw.send(b"< echo >")
        raw.expect(b"< echo >")
        wait_for_id(other, 0x181)  # the other client is served throughout
        counters = s.counters()
    assert counters["malformed_lines"] >= 2 and counters["clients_dropped"] == 0


def test_half_sent_command_then_close(channel: str) -> None:
    with served(channel) as s:
        with RawClient(s.port) as raw:
            raw.handshake(channel)
            raw.send(b"< send 12")
        with s.client() as bus:
            wait_for_id(bus, 0x181)
        assert s.counters()["half_sent_commands"] == 1


# python-can's client leaves its socket open when the handshake fails
@pytest.mark.filterwarnings("ignore::ResourceWarning")
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_wrong_channel_is_an_error_and_closes(channel: str) -> None:
    with served(channel) as s:
        with RawClient(s.port) as raw:
            raw.expect(b"< hi >")
            raw.send(b"< open can9 >")
            raw.expect(f"< error could not open bus can9: this server has {channel} >".encode())
            assert raw.closed_by_server()
        with pytest.raises(can.CanError, match="could not open bus"):
            can.Bus(interface="socketcand", host="127.0.0.1", port=s.port, channel="nope")
        gc.collect()  # its leaked socket is collected here, inside the filter


def test_commands_before_open_are_refused(channel: str) -> None:
    with served(channel) as s, RawClient(s.port) as raw:
        raw.expect(b"< hi >")
        raw.send(b"< rawmode >< send 123 0 >< echo >")
        raw.expect(b"< error no bus open: open CHANNEL first >")
        raw.expect(b"< error no bus open: open CHANNEL first >")
        raw.expect(b"< echo >")


def test_too_many_clients_are_refused(channel: str) -> None:
    with served(channel, max_clients=1) as s, RawClient(s.port) as first:
        first.expect(b"< hi >")
        with RawClient(s.port) as second:
            second.expect(b"< error too many clients >")
            assert second.closed_by_server()
        assert s.counters()["clients_refused"] == 1
