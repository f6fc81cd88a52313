"""socketcand's UDP discovery beacon: a ``<CANBeacon>`` XML datagram every few seconds.

Off by default. Sent to 127.0.0.1 for a loopback server, else to the broadcast address or
the host named in ``socketcand.beacon_address``; python-can's ``detect_beacon`` reads it.
"""

from __future__ import annotations

import asyncio
import logging
import socket
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

from omnid import __version__
from omnid.socketcand.params import SocketcandParams

log = logging.getLogger("omnid.socketcand")


def beacon_xml(name: str, url_host: str, port: int, channel: str | Sequence[str]) -> bytes:
    """The beacon of doc/protocol.md: device name, type, URL and a Bus element per channel.

    >>> xml = beacon_xml("host1", "127.0.0.1", 29536, "vcan0").decode()
    >>> xml.startswith('<CANBeacon name="host1" type="SocketCAN"'), xml[xml.index("<URL>"):]
    (True, '<URL>can://127.0.0.1:29536</URL><Bus name="vcan0"/></CANBeacon>')
    >>> beacon_xml("h", "::1", 1, ["vcan0", "vcan1"]).decode().count("<Bus name=")
    2
    """
    channels = [channel] if isinstance(channel, str) else list(channel)
    buses = "".join(f"<Bus name={quoteattr(c)}/>" for c in channels)
    return (
        f'<CANBeacon name={quoteattr(name)} type="SocketCAN" '
        f'description="omnid {__version__} motor controller emulator">'
        f"<URL>can://{url_host}:{port}</URL>{buses}</CANBeacon>"
    ).encode()


class Beacon:
    """Sends the beacon on the server's loop every ``beacon_interval_s``."""

    def __init__(
        self, params: SocketcandParams, address: tuple[str, int], channel: str | Sequence[str]
    ) -> None:
        self.params = params
        self.target = params.beacon_target
        host = address[0]
        url_host = socket.gethostname() if host in ("0.0.0.0", "::", "") else host
        self.datagram = beacon_xml(socket.gethostname(), url_host, address[1], channel)
        self._sock: socket.socket | None = None
        self._handle: asyncio.TimerHandle | None = None
        self.sent = 0

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        """Open the UDP socket and send the first beacon now."""
        sock = self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        if self.target[0] == "255.255.255.255":
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        log.info("socketcand: discovery beacon to %s:%d", *self.target)
        self._send(loop, loop.time())

    def _send(self, loop: asyncio.AbstractEventLoop, due_s: float) -> None:
        if self._sock is None:
            return
        try:
            self._sock.sendto(self.datagram, self.target)
            self.sent += 1
        except OSError as exc:
            log.debug("socketcand: beacon not sent: %s", exc)
        nxt = due_s + self.params.beacon_interval_s
        self._handle = loop.call_at(nxt, self._send, loop, nxt)

    def close(self) -> None:
        """Stop sending; close the socket."""
        if self._handle is not None:
            self._handle.cancel()
        if self._sock is not None:
            self._sock.close()
            self._sock = None
