"""``omnid drive``: command one node every 50 ms and print the bus, decoded, on any python-can bus.

The README's cansend/candump demo in one command, for buses the can-utils cannot reach
(socketcand, the in-process bus of another tool): ``omnid drive --socketcand 127.0.0.1``. Its
lines are those of ``candump -L | cantools decode --single-line`` (the commands it sends too),
decoded with the configuration's DBC and ``protocol.id_offset``.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from typing import Any, TextIO

import can

from omnid.cli.bus_options import add_bus_args, bus_spec
from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args, config_from_args
from omnid.daemon.busio import from_message, to_message
from omnid.protocol import (
    CanFrame,
    Command,
    CommandAll,
    FrameKind,
    Mode,
    Protocol,
    ProtocolParams,
    default_dbc_text,
    load_protocol,
    read_dbc_text,
)
from omnid.protocol.decoded_text import DecodedText
from omnid.protocol.files import DEFAULT_DBC_NAME

_EXAMPLES = [
    "omnid drive --socketcand 127.0.0.1 --channel vcan0   # node 1 at 1000 rpm via socketcand",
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
        "and print every frame sent and seen as `candump -L | cantools decode --single-line` "
        "does, decoded with the configuration's DBC (protocol.dbc, protocol.id_offset; omnid's "
        "by default). Ctrl+C stops.",
        _EXAMPLES,
    )
    add_bus_args(parser)
    drive = parser.add_argument_group("command")
    drive.add_argument("--node", type=int, default=1, choices=(1, 2, 3), help="node (1)")
    drive.add_argument("--rpm", type=float, default=1000.0, help="motor set speed, rpm (1000)")
    drive.add_argument("--period-s", type=float, default=0.05, help="command period, s (0.05)")
    drive.add_argument("--duration-s", type=float, default=0.0, help="stop after, s (0: never)")
    drive.add_argument("--watch-only", action="store_true", help="send nothing, only print")
    drive.add_argument("--ids", default="", help="print only these hex IDs, e.g. 181,281")
    add_config_args(parser)
    parser.set_defaults(handler=run)


def describe(frame: CanFrame, text: DecodedText) -> str:
    """``181#3E7A0400B2028C03 :: MC1_Feedback(EncoderCount: 293438 counts, ...)``.

    >>> text = DecodedText(default_dbc_text())
    >>> describe(CanFrame(0x201, bytes.fromhex("1027000001000000")), text)
    '201#1027000001000000 :: MC1_Command(TargetSpeed: 1000.0 rpm, Mode: Speed, Counter: 0)'
    """
    ident = f"{frame.can_id:08X}" if frame.is_extended else f"{frame.can_id:03X}"
    return f"{ident}#{frame.data.hex().upper()} :: {text.frame(frame)}"


def protocol_of(args: argparse.Namespace) -> tuple[Protocol, DecodedText]:
    """The configuration's protocol (to encode the commands) and its DBC's text decoder."""
    params = config_from_args(args).build(ProtocolParams)
    dbc = read_dbc_text(params.dbc) if params.dbc else default_dbc_text()
    name = params.dbc or DEFAULT_DBC_NAME
    return load_protocol(params), DecodedText(dbc, params.id_offset, name)


def command(proto: Protocol, node: int, rpm: float, counter: int) -> Command | CommandAll:
    """Speed mode at ``rpm`` for ``node``: its own command frame, or the one for all nodes
    (the others at 0 rpm) where the protocol has no per-node command."""
    if proto.supports(FrameKind.COMMAND):
        return Command(node, rpm, int(Mode.SPEED), counter)
    rpms = tuple(rpm if n == node else 0.0 for n in (1, 2, 3))
    return CommandAll((rpms[0], rpms[1], rpms[2]), int(Mode.SPEED), counter)


def run(args: argparse.Namespace) -> int:
    """Drive and print until Ctrl+C or ``--duration-s``."""
    spec = bus_spec(args)
    ids = {int(x, 16) for x in args.ids.split(",") if x.strip()}
    proto, text = protocol_of(args)
    with spec.open() as bus, contextlib.suppress(KeyboardInterrupt):
        _loop(bus, spec.channel, proto, text, args, ids, sys.stdout)
    return 0


def _loop(
    bus: can.BusABC,
    channel: str,
    proto: Protocol,
    text: DecodedText,
    args: argparse.Namespace,
    ids: set[int],
    out: TextIO,
) -> None:
    start = next_send = time.monotonic()
    counter = 0
    kind = FrameKind.COMMAND if proto.supports(FrameKind.COMMAND) else FrameKind.COMMAND_ALL
    while not args.duration_s or time.monotonic() - start < args.duration_s:
        now = time.monotonic()
        if not args.watch_only and now >= next_send:
            frame = proto.encode(command(proto, args.node, args.rpm, counter))
            bus.send(to_message(frame))
            if not ids or frame.can_id in ids:
                out.write(f"({time.time():.6f}) {channel} {describe(frame, text)}\n")
            counter = (counter + 1) % (proto.counter_modulus(kind) or 256)
            next_send += args.period_s * (1 + int((now - next_send) / args.period_s))
        wait_s = 0.1 if args.watch_only else max(next_send - time.monotonic(), 0.0)
        msg = bus.recv(wait_s)
        while msg is not None:
            if not ids or msg.arbitration_id in ids:
                out.write(f"({msg.timestamp:.6f}) {channel} {describe(from_message(msg), text)}\n")
            msg = bus.recv(0.0)
        out.flush()
