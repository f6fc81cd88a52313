"""Helpers of the socketcand tests: a realtime daemon with the server on a free loopback port,
python-can socketcand clients, and a raw TCP client speaking the protocol by hand."""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import time
from collections.abc import Iterator
from typing import Any

import can

from omnid.daemon.busio import BusSpec
from omnid.socketcand.params import SocketcandParams
from omnid.socketcand.service import SocketcandService
from tests.daemon.daemon_harness import RunningDaemon, make_setup

FEEDBACK_IDS = (0x181, 0x182, 0x183)
STATUS_IDS = (0x281, 0x282, 0x283)
HEARTBEAT_IDS = (0x701, 0x702, 0x703)
RESPONSE_IDS = (0x581, 0x582, 0x583)


@dataclasses.dataclass
class Served:
    """A running daemon and its socketcand service."""

    daemon: RunningDaemon
    service: SocketcandService
    channel: str

    @property
    def port(self) -> int:
        return self.service.address[1]

    def counters(self) -> dict[str, int]:
        return self.service.server.counters()

    def client(self, **kwargs: Any) -> can.BusABC:
        """python-can's own socketcand client on this server."""
        return can.Bus(
            interface="socketcand", host="127.0.0.1", port=self.port, channel=self.channel, **kwargs
        )


@contextlib.contextmanager
def served(channel: str, **changes: Any) -> Iterator[Served]:
    """A realtime daemon on virtual ``channel`` with socketcand on 127.0.0.1, port 0."""
    params = dataclasses.replace(SocketcandParams(listen="127.0.0.1:0"), **changes)
    params.validate()
    service = SocketcandService(params, BusSpec("virtual", channel))
    with RunningDaemon(make_setup(channel, services=[service])) as daemon:
        assert service.server.wait_ready(10.0), "socketcand server did not start"
        yield Served(daemon, service, channel)


def collect(bus: can.BusABC, duration_s: float) -> list[can.Message]:
    """Everything ``bus`` receives during ``duration_s``."""
    out = []
    end = time.monotonic() + duration_s
    while (left := end - time.monotonic()) > 0:
        msg = bus.recv(left)
        if msg is not None:
            out.append(msg)
    return out


def wait_for_id(bus: can.BusABC, can_id: int, timeout_s: float = 5.0) -> can.Message:
    """The first frame with ``can_id`` within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while (left := end - time.monotonic()) > 0:
        msg = bus.recv(left)
        if msg is not None and msg.arbitration_id == can_id:
            return msg
    raise AssertionError(f"no frame {can_id:X} within {timeout_s} s")


class RawClient:
    """A TCP client that speaks socketcand by hand (for malformed input and stalls)."""

    def __init__(self, port: int, rcvbuf: int | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf is not None:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(5.0)
        self.sock.connect(("127.0.0.1", port))
        self.buffer = b""

    def send(self, data: bytes) -> None:
        self.sock.sendall(data)

    def element(self, skip_frames: bool = True) -> bytes:
        """The next ``< ... >`` element from the server (frame lines skipped by default)."""
        while True:
            while b">" not in self.buffer:
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise ConnectionError(f"closed by the server; buffer {self.buffer[:80]!r}")
                self.buffer += chunk
            end = self.buffer.index(b">") + 1
            start = self.buffer.index(b"<")
            element, self.buffer = self.buffer[start:end], self.buffer[end:]
            if not (skip_frames and element.startswith(b"< frame ")):
                return element

    def expect(self, element: bytes) -> None:
        got = self.element()
        assert got == element, f"expected {element!r}, got {got!r}"

    def handshake(self, channel: str, mode: bytes = b"< rawmode >") -> None:
        self.expect(b"< hi >")
        self.send(f"< open {channel} >".encode())
        self.expect(b"< ok >")
        self.send(mode)
        self.expect(b"< ok >")

    def closed_by_server(self, timeout_s: float = 5.0) -> bool:
        """Read until EOF or reset; True when the server closed the connection in time."""
        self.sock.settimeout(timeout_s)
        try:
            while self.sock.recv(65536):
                pass
        except ConnectionResetError:
            return True
        except TimeoutError:
            return False
        return True

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> RawClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
