"""``omnid drive``: command one node every 50 ms and print the bus, decoded, on any python-can bus.

The README's cansend/candump demo in one command, for buses the can-utils cannot reach
(socketcand, the in-process bus of another tool): ``omnid drive --socketcand 127.0.0.1``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import time
from typing import Any, TextIO

import can

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command
from omnid.daemon.busio import BusSpec, from_message, to_message
from omnid.daemon.params import parse_bus_args
from omnid.protocol import CanFrame, Command, Mode, Protocol, load_default_protocol
from omnid.socketcand.params import parse_listen

_EXAMPLES = [
    "omnid drive --socketcand 127.0.0.1            # node 1 at 1000 rpm through omnid's socketcand",
    "omnid drive --interface socketcan --channel vcan0 --node 2 --rpm -500",
    "omnid drive --socketcand 127.0.0.1 --watch-only --ids 181,281   # only print",
]


def add_parser(subparsers: Any) -> None:
    """Register ``omnid drive``."""
    parser = add_command(
        subparsers,
        "drive",
        SUMMARIES["drive"],
        "Send MCn_Command (speed mode, rolling counter) every --period-s on any python-can bus "
        "and print every frame seen, candump -L style, decoded with omnid's DBC. Ctrl+C stops.",
        _EXAMPLES,
    )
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
    drive = parser.add_argument_group("command")
    drive.add_argument("--node", type=int, default=1, choices=(1, 2, 3), help="node (1)")
    drive.add_argument("--rpm", type=float, default=1000.0, help="motor set speed, rpm (1000)")
    drive.add_argument("--period-s", type=float, default=0.05, help="command period, s (0.05)")
    drive.add_argument("--duration-s", type=float, default=0.0, help="stop after, s (0: never)")
    drive.add_argument("--watch-only", action="store_true", help="send nothing, only print")
    drive.add_argument("--ids", default="", help="print only these hex IDs, e.g. 181,281")
    parser.set_defaults(handler=run)


def bus_spec(args: argparse.Namespace) -> BusSpec:
    """The bus of the options (``--socketcand`` sets interface, host and port)."""
    kwargs = parse_bus_args(args.bus_arg, "--bus-arg")
    interface = args.interface
    if args.socketcand:
        host, port = parse_listen(args.socketcand, "--socketcand")
        interface = "socketcand"
        kwargs = {"host": host, "port": port, **kwargs}
    return BusSpec(interface, args.channel, kwargs)


def describe(frame: CanFrame, proto: Protocol) -> str:
    """``181#3E7A0400B2028C03 :: Feedback(node=1, ...)``."""
    ident = f"{frame.can_id:08X}" if frame.is_extended else f"{frame.can_id:03X}"
    return f"{ident}#{frame.data.hex().upper()} :: {proto.decode(frame)}"


def run(args: argparse.Namespace) -> int:
    """Drive and print until Ctrl+C or ``--duration-s``."""
    spec = bus_spec(args)
    # python-can's socketcand client warns at every read that ends inside a line
    logging.getLogger("can.interfaces.socketcand").setLevel(logging.ERROR)
    ids = {int(x, 16) for x in args.ids.split(",") if x.strip()}
    proto = load_default_protocol()
    with spec.open() as bus, contextlib.suppress(KeyboardInterrupt):
        _loop(bus, spec.channel, proto, args, ids, sys.stdout)
    return 0


def _loop(
    bus: can.BusABC,
    channel: str,
    proto: Protocol,
    args: argparse.Namespace,
    ids: set[int],
    out: TextIO,
) -> None:
    start = next_send = time.monotonic()
    counter = 0
    while not args.duration_s or time.monotonic() - start < args.duration_s:
        now = time.monotonic()
        if not args.watch_only and now >= next_send:
            cmd = Command(args.node, args.rpm, int(Mode.SPEED), counter)
            bus.send(to_message(proto.encode(cmd)))
            counter = (counter + 1) % 256
            next_send += args.period_s * (1 + int((now - next_send) / args.period_s))
        wait_s = 0.1 if args.watch_only else max(next_send - time.monotonic(), 0.0)
        msg = bus.recv(wait_s)
        while msg is not None:
            if not ids or msg.arbitration_id in ids:
                out.write(f"({msg.timestamp:.6f}) {channel} {describe(from_message(msg), proto)}\n")
            msg = bus.recv(0.0)
        out.flush()
