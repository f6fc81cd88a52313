"""``omnid monitor``: a live terminal view of a running omnid, or a PlotJuggler UDP feed."""

from __future__ import annotations

import argparse
import json
import socket
import time
from collections import deque
from typing import Any

import zenoh

from omnid.cli.commands import SUMMARIES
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
from omnid.telemetry.session import open_session
from omnid.telemetry.state_record import flatten, state_code

PLOTJUGGLER_DEFAULT = "127.0.0.1:9870"
_CLEAR = "\x1b[H\x1b[J"


def add_parser(subparsers: Any) -> None:
    """Register ``omnid monitor``."""
    parser = add_command(
        subparsers,
        "monitor",
        SUMMARIES["monitor"],
        "Subscribe to omnid/<robot>/state and events. Without options: a terminal view "
        "refreshed at 10 Hz (pose, velocities, per-wheel slip, force, current, temperature, "
        "state, flags). With --plotjuggler: forward every state record as a flat JSON datagram "
        "(the trace columns t_s, x_m, slip1_mps, ...) to PlotJuggler's UDP server (use field "
        "/t_s as the timestamp).",
        [
            "omnid monitor",
            "omnid monitor --robot robot2",
            "omnid monitor --all      # every robot alive (a team: omnid/a, omnid/b, ...)",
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
        "--all",
        action="store_true",
        help="every robot whose liveliness token is seen (omnid/*/alive), one view each",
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
        self.world_sub = session.declare_subscriber(
            f"{prefix}/world", zenoh.handlers.RingChannel(16)
        )
        self.alive_sub = session.liveliness().declare_subscriber(
            f"{prefix}/alive", zenoh.handlers.RingChannel(16), history=True
        )
        self.record: dict[str, Any] | None = None
        self.received_at = 0.0
        self.events: deque[dict[str, Any]] = deque(maxlen=20)
        self.alive: bool | None = None
        self.trail: deque[tuple[float, float]] = deque(maxlen=400)
        self.world: dict[str, Any] | None = None  #: the latest world record (on a field)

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
        while (sample := self.world_sub.try_recv()) is not None:
            value = decode_value(sample)
            if isinstance(value, dict):
                self.world = value
        while (sample := self.alive_sub.try_recv()) is not None:
            self.alive = sample.kind == zenoh.SampleKind.PUT
        return records


def alive_robots(session: zenoh.Session, timeout_s: float) -> list[str]:
    """Names of the robots whose ``omnid/<name>/alive`` token is seen, sorted."""
    replies = session.liveliness().get("omnid/*/alive", timeout=timeout_s)
    keys = [str(r.ok.key_expr) for r in replies if r.ok is not None]
    return sorted({k.split("/")[1] for k in keys if k.count("/") == 2})


def run(args: argparse.Namespace) -> int:
    """Run the view until Ctrl+C, --duration, or (with --once) one screen."""
    params = params_from_args(args)
    target = None if args.plotjuggler is None else parse_host_port(args.plotjuggler)
    with open_session(session_spec(args, params, daemon=False)) as session:
        if args.all:
            if target is not None:
                raise UsageError("--all shows terminal views; --plotjuggler takes one --robot")
            return _all(session, args)
        robot = robot_name(args, params)
        feed = _Feed(session, robot)
        try:
            if args.once:
                return _once(feed, robot, args.timeout)
            return _loop(feed, robot, target, args.duration)
        except KeyboardInterrupt:
            return 0


def _all(session: zenoh.Session, args: argparse.Namespace) -> int:
    """``--all``: a view per robot alive, stacked; with ``--once`` one screen of each."""
    robots = alive_robots(session, args.timeout)
    if not robots:
        raise OperationError(f"no omnid robot alive (omnid/*/alive) within {args.timeout:g} s")
    feeds = {robot: _Feed(session, robot) for robot in robots}
    deadline = time.monotonic() + (args.timeout if args.once else 0.0)
    start = time.monotonic()
    try:
        while True:
            for feed in feeds.values():
                feed.drain()
            waiting = any(f.record is None for f in feeds.values())
            if args.once and waiting and time.monotonic() < deadline:
                time.sleep(0.02)
                continue
            screens = [
                render(
                    robot,
                    f.record,
                    f.events,
                    f.alive,
                    None if args.once else _age(f),
                    f.trail,
                    f.world,
                )
                for robot, f in feeds.items()
            ]
            print(("" if args.once else _CLEAR) + "\n\n".join(screens), flush=True)
            if args.once:
                missing = [robot for robot, f in feeds.items() if f.record is None]
                if missing:
                    raise OperationError(f"no state record of {', '.join(missing)}")
                return 0
            if args.duration is not None and time.monotonic() - start >= args.duration:
                return 0
            time.sleep(0.1)
    except KeyboardInterrupt:
        return 0


def _age(feed: _Feed) -> float | None:
    return time.monotonic() - feed.received_at if feed.record else None


def _once(feed: _Feed, robot: str, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    while feed.record is None and time.monotonic() < deadline:
        feed.drain()
        time.sleep(0.02)
    print(render(robot, feed.record, feed.events, feed.alive, world=feed.world))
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
                screen = render(
                    robot, feed.record, feed.events, feed.alive, age, feed.trail, feed.world
                )
                print(_CLEAR + screen, flush=True)
            next_s += period_s
            time.sleep(max(0.0, next_s - time.monotonic()))
    finally:
        if sock is not None:
            sock.close()
            print()
    return 0
