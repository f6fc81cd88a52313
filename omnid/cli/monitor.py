"""``omnid monitor``: a live terminal view of a running omnid, or a PlotJuggler UDP feed."""

from __future__ import annotations

import argparse
import json
import socket
import time
from collections import deque
from typing import Any

import zenoh

from omnid.cli.options import add_command, add_config_args
from omnid.cli.telemetry_options import params_from_args
from omnid.errors import OperationError, UsageError
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    robot_name,
    session_spec,
)
from omnid.telemetry.monitor_text import render
from omnid.telemetry.record import flatten, state_code
from omnid.telemetry.session import open_session

PLOTJUGGLER_DEFAULT = "127.0.0.1:9870"
_CLEAR = "\x1b[H\x1b[J"


def add_parser(subparsers: Any) -> None:
    """Register ``omnid monitor``."""
    parser = add_command(
        subparsers,
        "monitor",
        "watch a running omnid live (terminal view or PlotJuggler)",
        "Subscribe to omnid/<robot>/state and events. Without options: a terminal view "
        "refreshed at 10 Hz (pose, velocities, per-wheel slip, force, current, temperature, "
        "state, flags). With --plotjuggler: forward every state record as a flat JSON datagram "
        "(the trace columns t_s, x_m, slip1_mps, ...) to PlotJuggler's UDP server (use field "
        "/t_s as the timestamp).",
        [
            "omnid monitor",
            "omnid monitor --robot robot2",
            "omnid monitor --plotjuggler",
            "omnid monitor --plotjuggler 192.168.1.20:9870",
            "omnid monitor --once   # print one screen and exit",
        ],
    )
    parser.add_argument(
        "--plotjuggler",
        nargs="?",
        const=PLOTJUGGLER_DEFAULT,
        default=None,
        metavar="HOST:PORT",
        help=f"send JSON datagrams to PlotJuggler (default {PLOTJUGGLER_DEFAULT})",
    )
    parser.add_argument(
        "--once", action="store_true", help="wait for one record, print one screen and exit"
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="stop after S seconds (default: until Ctrl+C)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="with --once: how long to wait for a record (default 5)",
    )
    add_zenoh_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=run)


def parse_host_port(text: str) -> tuple[str, int]:
    """``"127.0.0.1:9870"`` -> ``("127.0.0.1", 9870)``; UsageError (a ValueError) otherwise."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise UsageError(f"--plotjuggler {text!r}: expected HOST:PORT, e.g. {PLOTJUGGLER_DEFAULT}")
    return host.strip("[]"), int(port)


def plotjuggler_datagram(record: dict[str, Any]) -> bytes:
    """The numeric trace columns of a record (``t_s``, ``x_m``, ``slip1_mps``, ...) as JSON."""
    flat = flatten(record)
    numbers = {k: v for k, v in flat.items() if isinstance(v, (int, float))}
    for i in (1, 2, 3):
        numbers[f"state{i}"] = state_code(str(flat.get(f"state{i}", "")))
    return json.dumps(numbers).encode()


class _Feed:
    """The three subscriptions of a monitor, drained without blocking."""

    def __init__(self, session: zenoh.Session, robot: str) -> None:
        prefix = f"omnid/{robot}"
        self.state = session.declare_subscriber(f"{prefix}/state", zenoh.handlers.RingChannel(256))
        self.events_sub = session.declare_subscriber(
            f"{prefix}/events", zenoh.handlers.RingChannel(256)
        )
        self.alive_sub = session.liveliness().declare_subscriber(
            f"{prefix}/alive", zenoh.handlers.RingChannel(16), history=True
        )
        self.record: dict[str, Any] | None = None
        self.received_at = 0.0
        self.events: deque[dict[str, Any]] = deque(maxlen=20)
        self.alive: bool | None = None
        self.trail: deque[tuple[float, float]] = deque(maxlen=400)

    def drain(self) -> list[dict[str, Any]]:
        """New state records since the last call (the latest is kept in ``record``)."""
        records = []
        while (sample := self.state.try_recv()) is not None:
            try:
                value = decode_value(sample)
            except ValueError:
                continue
            if isinstance(value, dict):
                records.append(value)
        if records:
            self.record, self.received_at = records[-1], time.monotonic()
            pose = self.record.get("pose", {})
            if isinstance(pose.get("x_m"), float) and isinstance(pose.get("y_m"), float):
                self.trail.append((pose["x_m"], pose["y_m"]))
        while (sample := self.events_sub.try_recv()) is not None:
            value = decode_value(sample)
            if isinstance(value, dict):
                self.events.append(value)
        while (sample := self.alive_sub.try_recv()) is not None:
            self.alive = sample.kind == zenoh.SampleKind.PUT
        return records


def run(args: argparse.Namespace) -> int:
    """Run the view until Ctrl+C, --duration, or (with --once) one screen."""
    params = params_from_args(args)
    robot = robot_name(args, params)
    target = None if args.plotjuggler is None else parse_host_port(args.plotjuggler)
    with open_session(session_spec(args, params, daemon=False)) as session:
        feed = _Feed(session, robot)
        try:
            if args.once:
                return _once(feed, robot, args.timeout)
            return _loop(feed, robot, target, args.duration)
        except KeyboardInterrupt:
            return 0


def _once(feed: _Feed, robot: str, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    while feed.record is None and time.monotonic() < deadline:
        feed.drain()
        time.sleep(0.02)
    print(render(robot, feed.record, feed.events, feed.alive))
    if feed.record is None:
        raise OperationError(f"no state record of {robot} within {timeout_s:g} s")
    return 0


def _loop(feed: _Feed, robot: str, target: tuple[str, int] | None, duration: float | None) -> int:
    period_s = 0.1 if target is None else 0.01
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if target else None
    start = next_s = time.monotonic()
    sent = 0
    try:
        while duration is None or time.monotonic() - start < duration:
            records = feed.drain()
            if sock is not None and target is not None:
                for record in records:
                    sock.sendto(plotjuggler_datagram(record), target)
                sent += len(records)
                if int(next_s) != int(next_s + period_s):  # about once a second
                    print(f"\r{sent} records sent to {target[0]}:{target[1]}", end="", flush=True)
            else:
                age = time.monotonic() - feed.received_at if feed.record else None
                screen = render(robot, feed.record, feed.events, feed.alive, age, feed.trail)
                print(_CLEAR + screen, flush=True)
            next_s += period_s
            time.sleep(max(0.0, next_s - time.monotonic()))
    finally:
        if sock is not None:
            sock.close()
            print()
    return 0
