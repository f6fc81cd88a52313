#!/usr/bin/env python3
"""Feedback jitter of ``omnid run`` with telemetry at 1 kHz, and with the Foxglove bridge and a
client connected, against both off, side by side.

Runs the real daemon (realtime, python-can ``virtual`` bus, default 1 kHz controller and
feedback) in alternating rounds: without any service ("off"); with the telemetry service
publishing a state record every tick to a zenoh subscriber in another process (the daemon
connects to it) ("on"); and with the Foxglove bridge (default rates: pose and scene 50 Hz,
signals 100 Hz; with --foxglove-frames also the raw CAN frames) serving a Foxglove WebSocket
client in another process subscribed to every channel ("foxglove"; only the jitter after it
has subscribed counts).
A first 1 s round without telemetry warms up (JIT) and is discarded. The daemon's own
feedback jitter statistics (deviation of feedback frame times from the 1 ms period) are printed
per round and pooled per mode, with the added p99.

    .venv/bin/python scripts/bench_telemetry.py [--seconds 3] [--rounds 3] [--encoding json]
                                                [--no-foxglove] [--foxglove-frames]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import socket
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from omnid.daemon.clock import new_event_loop
from omnid.daemon.composition import RobotSetup
from omnid.daemon.core import Daemon, DaemonSetup
from omnid.daemon.params import BusParams, DaemonParams
from omnid.nodes import FirmwareParams
from omnid.physics import RobotParams
from omnid.profiles.dbc import DbcDrive
from omnid.protocol import load_default_protocol
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.service import TelemetryService
from omnid.telemetry.session import SessionSpec

_SUBSCRIBER = textwrap.dedent("""
    import sys, time, zenoh
    from omnid.telemetry.session import SessionSpec, open_session
    count = [0]
    with open_session(SessionSpec(listen=(sys.argv[1],))) as s:
        sub = s.declare_subscriber("omnid/bench/state",
                                   lambda _: count.__setitem__(0, count[0] + 1))
        print("ready", flush=True)
        sys.stdin.readline()
        print(count[0], flush=True)
""")
# a Foxglove WebSocket client: (re)connects, subscribes to every channel, counts messages
_FOXGLOVE_CLIENT = textwrap.dedent("""
    import asyncio, json, sys, websockets
    count = [0]
    async def session(port):
        async with websockets.connect(f"ws://127.0.0.1:{port}",
                                      subprotocols=["foxglove.sdk.v1"]) as ws:
            subscribed = set()
            async for raw in ws:
                if isinstance(raw, bytes):
                    count[0] += 1
                    continue
                msg = json.loads(raw)
                if msg["op"] == "advertise":
                    new = [c["id"] for c in msg["channels"] if c["id"] not in subscribed]
                    subscribed.update(new)
                    subs = [{"id": i, "channelId": i} for i in new]
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    async def main(port):
        stop = asyncio.ensure_future(asyncio.to_thread(sys.stdin.readline))
        print("ready", flush=True)
        while not stop.done():
            try:
                await asyncio.wait_for(session(port), 60)
            except (OSError, websockets.ConnectionClosed, asyncio.TimeoutError):
                await asyncio.sleep(0.05)
        print(count[0], flush=True)
    asyncio.run(main(int(sys.argv[1])))
""")
_ids = itertools.count()


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def foxglove_service(channel: str, port: int, frames: bool) -> Any:
    """The bridge at default rates, serving the raw frames of ``channel`` too (if ``frames``)."""
    from omnid.daemon.busio import BusSpec
    from omnid.foxglove.bridge import BridgeRobot, FoxgloveService
    from omnid.foxglove.params import FoxgloveParams

    params = FoxgloveParams(listen=f"127.0.0.1:{port}", can_frames=frames)
    spec = BusSpec("virtual", channel)
    robot = BridgeRobot("bench", RobotParams(), 0, spec, load_default_protocol())
    return FoxgloveService(params, [robot])


async def one_round(
    seconds: float, make_service: Callable[[str], Any] | None = None
) -> tuple[Daemon, Any]:
    channel = f"bench-{next(_ids)}"
    service = make_service(channel) if make_service else None
    setup = DaemonSetup(
        bus=BusParams(interface="virtual", channel=channel),
        daemon=DaemonParams(jitter_window=100_000),
        robots=(
            RobotSetup(
                None, channel, RobotParams(), FirmwareParams(), DbcDrive(load_default_protocol())
            ),
        ),
        services=[service] if service else [],
    )
    daemon = Daemon(setup)
    stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(stop))
    if service is not None and service.name == "foxglove":
        deadline = time.monotonic() + 10
        while not service.channels.signals.has_sinks() and time.monotonic() < deadline:
            await asyncio.sleep(0.01)  # the client process (re)connects and subscribes
        daemon.first_sample = daemon.outbox.jitters[0].samples  # type: ignore[attr-defined]
    await asyncio.sleep(seconds)
    stop.set()
    await task
    return daemon, service


def samples_us(daemon: Daemon) -> np.ndarray:
    """The daemon's recorded |period - nominal| samples in us (its window of recent frames;
    read from the private ring so that rounds can be pooled)."""
    jitter = daemon.outbox.jitters[0]
    count = min(jitter.samples, jitter._ring.shape[0])
    first = getattr(daemon, "first_sample", 0)
    return np.asarray(jitter._ring[first:count], dtype=float) * 1e6


def after_tick_cost_us(params: TelemetryParams, calls: int = 20_000) -> tuple[float, float]:
    """Median and p99 wall time of one ``after_tick`` (snapshot + queue hand-off), us.

    Every call is due (one record per 1 ms tick); the publisher thread encodes and puts.
    """
    from omnid.daemon.events import EventSink
    from omnid.daemon.faults import FaultKnobs
    from omnid.daemon.service import RobotHandle, ServiceContext
    from omnid.daemon.stats import Counters
    from omnid.nodes import DriveView, NodeBank
    from omnid.physics import Robots

    robot = RobotParams()
    robots = Robots(robot)
    bank = NodeBank(
        load_default_protocol(), DriveView(robots, 0), FirmwareParams(), robot.controller
    )
    bank.boot(0.0)
    loop = asyncio.new_event_loop()
    service = TelemetryService(params, SessionSpec(), robot)  # a session with no peer
    events = EventSink(Counters())
    member = RobotHandle(None, 0, bank, events, "bench")
    ctx = ServiceContext(loop, None, robots, events, FaultKnobs(0), dict, False, (member,))
    loop.run_until_complete(service.start(ctx))
    times = np.empty(calls)
    for i in range(calls):
        t = (i + 1) * 1e-3
        t0 = time.perf_counter()
        service.after_tick(t)
        times[i] = time.perf_counter() - t0
    loop.run_until_complete(service.close())
    loop.close()
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def foxglove_after_tick_cost_us(calls: int = 20_000) -> tuple[float, float]:
    """Median and p99 wall time of the bridge's ``after_tick`` (no client), us."""
    from omnid.daemon.events import EventSink
    from omnid.daemon.faults import FaultKnobs
    from omnid.daemon.service import RobotHandle, ServiceContext
    from omnid.daemon.stats import Counters
    from omnid.foxglove.bridge import BridgeRobot, FoxgloveService
    from omnid.foxglove.params import FoxgloveParams
    from omnid.nodes import DriveView, NodeBank
    from omnid.physics import Robots

    robot = RobotParams()
    robots = Robots(robot)
    bank = NodeBank(
        load_default_protocol(), DriveView(robots, 0), FirmwareParams(), robot.controller
    )
    bank.boot(0.0)
    loop = asyncio.new_event_loop()
    service = FoxgloveService(FoxgloveParams(listen="127.0.0.1:0"), [BridgeRobot("bench", robot)])
    events = EventSink(Counters())
    member = RobotHandle(None, 0, bank, events, "bench")
    ctx = ServiceContext(loop, None, robots, events, FaultKnobs(0), dict, False, (member,))
    loop.run_until_complete(service.start(ctx))
    times = np.empty(calls)
    for i in range(calls):
        t = (i + 1) * 1e-3
        t0 = time.perf_counter()
        service.after_tick(t)
        times[i] = time.perf_counter() - t0
    loop.run_until_complete(service.close())
    loop.close()
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def _helper(code: str, arg: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", code, arg], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    proc.stdout.readline()  # "ready"
    return proc


def _stop_helper(proc: subprocess.Popen[str]) -> int:
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write("\n")
    proc.stdin.flush()
    count = int(proc.stdout.readline() or 0)
    proc.wait(5)
    return count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds per round")
    ap.add_argument("--rounds", type=int, default=3, help="rounds per mode (alternating)")
    ap.add_argument("--encoding", choices=("json", "binary"), default="json")
    ap.add_argument("--no-foxglove", action="store_true", help="skip the Foxglove rounds")
    ap.add_argument(
        "--foxglove-frames",
        action="store_true",
        help="Foxglove rounds with the raw CAN frame channel (foxglove.can_frames = true)",
    )
    args = ap.parse_args()
    endpoint = free_endpoint()
    params = replace(
        TelemetryParams(),
        robot_name="bench",
        state_rate_hz=1000.0,
        listen="",
        connect=endpoint,
        encoding=args.encoding,
    )
    modes = ("off", "on") if args.no_foxglove else ("off", "on", "foxglove")
    port = free_port()
    sub = _helper(_SUBSCRIBER, endpoint)
    client = None if args.no_foxglove else _helper(_FOXGLOVE_CLIENT, str(port))
    makers: dict[str, Callable[[str], Any] | None] = {
        "off": None,
        "on": lambda _ch: TelemetryService(params, SessionSpec(connect=(endpoint,)), RobotParams()),
        "foxglove": lambda ch: foxglove_service(ch, port, args.foxglove_frames),
    }
    loop = new_event_loop(precise=True)
    pooled: dict[str, list[np.ndarray]] = {m: [] for m in modes}
    published = logged = 0
    print(
        f"feedback jitter, {args.seconds:g} s rounds, telemetry 1 kHz {args.encoding} "
        "to a subscriber process; Foxglove bridge at default rates to a client process"
    )
    print(
        f"{'round':>5} {'mode':>9} {'p50 us':>8} {'p99 us':>8} {'max us':>8} "
        f"{'frames':>7} {'records':>8} {'dropped':>7}"
    )
    try:
        loop.run_until_complete(one_round(1.0))  # warm-up: JIT compilation, caches
        for r in range(args.rounds):
            for mode in modes:
                daemon, service = loop.run_until_complete(one_round(args.seconds, makers[mode]))
                s = samples_us(daemon)
                pooled[mode].append(s)
                if mode == "foxglove":
                    counts = service.service_counters()
                    # pose, /tf and scene go together
                    sent = 3 * counts["pose"] + sum(counts[k] for k in ("signals", "log", "can"))
                    dropped = sum(v for k, v in counts.items() if k.endswith("_dropped"))
                    logged += sent
                else:
                    counts = service.telemetry_counters() if service else {}
                    sent, dropped = counts.get("state_sent", 0), counts.get("state_dropped", 0)
                    published += sent
                print(
                    f"{r + 1:>5} {mode:>9} {np.percentile(s, 50):8.1f} "
                    f"{np.percentile(s, 99):8.1f} {s.max():8.1f} {len(s):7d} "
                    f"{sent:8d} {dropped:7d}"
                )
                time.sleep(0.2)
    finally:
        loop.close()
        received = _stop_helper(sub)
        seen = _stop_helper(client) if client is not None else 0
    off = np.concatenate(pooled["off"])
    p99_off = np.percentile(off, 99)
    for mode in modes:
        pool = np.concatenate(pooled[mode])
        print(
            f"pooled {mode:>8}: p50 {np.percentile(pool, 50):.1f} us  "
            f"p99 {np.percentile(pool, 99):.1f} us"
        )
    on = np.concatenate(pooled["on"])
    print(
        f"added p99, zenoh: {np.percentile(on, 99) - p99_off:+.1f} us (target < 50 us); "
        f"records published {published}, received by the subscriber {received}"
    )
    if client is not None:
        fox = np.concatenate(pooled["foxglove"])
        print(
            f"added p99, Foxglove: {np.percentile(fox, 99) - p99_off:+.1f} us (target < 50 us); "
            f"messages logged {logged} (CAN frames included), received by the client {seen}"
        )
    med, p99 = after_tick_cost_us(replace(params, connect=""))
    print(
        f"after_tick on the loop (snapshot + hand-off to the zenoh thread, no peer): "
        f"median {med:.1f} us, p99 {p99:.1f} us"
    )
    if client is not None:
        med, p99 = foxglove_after_tick_cost_us()
        print(
            f"after_tick of the Foxglove bridge (decimation, snapshot at 100 Hz, hand-off): "
            f"median {med:.2f} us, p99 {p99:.1f} us"
        )


if __name__ == "__main__":
    main()
