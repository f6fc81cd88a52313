"""The ``socketcand`` config section: where the server listens and how much it holds per client."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.listen_address import is_loopback, parse_host_port
from omnid.schema import ParameterError, check_fields, param

#: socketcand's usual TCP port, used when ``listen`` names only a host
DEFAULT_PORT = 29536
#: where socketcand sends its discovery beacon (UDP)
BEACON_PORT = 42000


def parse_listen(text: str, key: str = "socketcand.listen") -> tuple[str, int]:
    """``socketcand.listen`` -> (host, port), port 29536 unless given.

    >>> parse_listen("localhost"), parse_listen(":0"), parse_listen("[::1]:29537")
    (('localhost', 29536), ('127.0.0.1', 0), ('::1', 29537))
    """
    return parse_host_port(text, key, DEFAULT_PORT)


@dataclass(frozen=True)
class SocketcandParams:
    """The socketcand TCP server of ``omnid run`` (off unless ``listen`` is set)."""

    listen: str = param(
        "",
        unit="-",
        doc="HOST[:PORT] to serve socketcand on (port 29536 by default); empty = off; "
        "use a non-loopback address only on a trusted network (no authentication)",
    )
    queue_frames: int = param(
        4096,
        unit="frames",
        ge=16,
        le=1_000_000,
        doc="frames held for a client that reads slower than the bus; beyond, it is dropped",
    )
    max_line_bytes: int = param(
        512, unit="B", ge=64, le=65536, doc="longest command accepted; longer ones get an error"
    )
    max_clients: int = param(16, unit="-", ge=1, le=1024, doc="connections served at once")
    beacon: bool = param(
        False, unit="-", doc="send socketcand's UDP discovery beacon every beacon_interval_s"
    )
    beacon_address: str = param(
        "",
        unit="-",
        doc="host the beacon goes to (UDP port 42000); empty = 127.0.0.1 for a loopback "
        "server, else the broadcast address 255.255.255.255",
    )
    beacon_interval_s: float = param(
        2.0, unit="s", gt=0.0, le=60.0, doc="beacon period (socketcand: at most 3 s)"
    )

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) to bind."""
        return parse_listen(self.listen)

    @property
    def beacon_target(self) -> tuple[str, int]:
        """(host, port) the beacon is sent to."""
        if self.beacon_address:
            return self.beacon_address, BEACON_PORT
        return ("127.0.0.1" if is_loopback(self.address[0]) else "255.255.255.255", BEACON_PORT)

    def validate(self) -> None:
        """Check every field and that ``listen`` / ``beacon_address`` parse."""
        check_fields(self, "socketcand")
        if self.listen:
            parse_listen(self.listen)
        if self.beacon_address != self.beacon_address.strip() or " " in self.beacon_address:
            raise ParameterError("socketcand.beacon_address", self.beacon_address, "one host name")
