"""The bus options of the client commands that talk to a robot's bus (``drive``, ``excite``)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omnid.daemon.busio import BusSpec


def add_bus_args(parser: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    """``--interface``, ``--channel``, ``--socketcand HOST[:PORT]`` and ``--bus-arg``; returns
    the group (a command may add its own bus options to it)."""
    bus = parser.add_argument_group("bus")
    bus.add_argument("--interface", default="socketcan", help="python-can interface (socketcan)")
    bus.add_argument("--channel", default="vcan0", help="python-can channel (vcan0)")
    bus.add_argument(
        "--socketcand",
        metavar="HOST[:PORT]",
        help="shortcut for --interface socketcand with host and port (29536 by default)",
    )
    bus.add_argument(
        "--bus-arg", action="append", default=[], metavar="KEY=VALUE", help="extra bus argument"
    )
    return bus


def bus_spec(args: argparse.Namespace) -> BusSpec:
    """The bus of the options (``--socketcand`` sets interface, host and port)."""
    from omnid.daemon.busio import BusSpec
    from omnid.daemon.params import parse_bus_args
    from omnid.socketcand.params import parse_listen

    kwargs = parse_bus_args(args.bus_arg, "--bus-arg")
    interface = args.interface
    if args.socketcand:
        host, port = parse_listen(args.socketcand, "--socketcand")
        interface = "socketcand"
        kwargs = {"host": host, "port": port, **kwargs}
    return BusSpec(interface, args.channel, kwargs)
