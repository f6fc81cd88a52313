#!/usr/bin/env python3
"""Feedback jitter of ``omnid run`` with telemetry at 1 kHz against telemetry off, side by side.

Runs the real daemon (realtime, python-can ``virtual`` bus, default 1 kHz controller and
feedback) in alternating rounds: without any service, then with the telemetry service
publishing a state record every tick to a zenoh subscriber in another process (the
daemon connects to it). A first 1 s round without telemetry warms up (JIT) and is discarded.
The daemon's own feedback jitter statistics (deviation of feedback frame times from the
1 ms period) are printed per round and pooled per mode, with the added p99.

    .venv/bin/python scripts/bench_telemetry.py [--seconds 3] [--rounds 3] [--encoding json]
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
from dataclasses import replace

import numpy as np

from omnid.daemon.clock import new_event_loop
from omnid.daemon.core import Daemon, DaemonSetup
from omnid.daemon.params import BusParams, DaemonParams
from omnid.nodes import FirmwareParams
from omnid.physics import RobotParams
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
_ids = itertools.count()


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


async def one_round(seconds: float, telemetry: TelemetryService | None) -> Daemon:
    setup = DaemonSetup(
        bus=BusParams(interface="virtual", channel=f"bench-{next(_ids)}"),
        daemon=DaemonParams(jitter_window=100_000),
        robot=RobotParams(),
        firmware=FirmwareParams(),
        protocol=load_default_protocol(),
        services=[telemetry] if telemetry else [],
    )
    daemon = Daemon(setup)
    stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(stop))
    await asyncio.sleep(seconds)
    stop.set()
    await task
    return daemon


def samples_us(daemon: Daemon) -> np.ndarray:
    """The daemon's recorded |period - nominal| samples in us (its window of recent frames;
    read from the private ring so that rounds can be pooled)."""
    jitter = daemon.jitter
    count = min(jitter.samples, jitter._ring.shape[0])
    return np.asarray(jitter._ring[:count], dtype=float) * 1e6


def after_tick_cost_us(params: TelemetryParams, calls: int = 20_000) -> tuple[float, float]:
    """Median and p99 wall time of one ``after_tick`` (snapshot + queue hand-off), us.

    Every call is due (one record per 1 ms tick); the publisher thread encodes and puts.
    """
    from omnid.daemon.events import EventSink
    from omnid.daemon.faults import FaultKnobs
    from omnid.daemon.service import ServiceContext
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
    ctx = ServiceContext(
        loop, None, robots, bank, EventSink(Counters()), FaultKnobs(0), dict, False
    )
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds per round")
    ap.add_argument("--rounds", type=int, default=3, help="rounds per mode (alternating)")
    ap.add_argument("--encoding", choices=("json", "binary"), default="json")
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
    sub = subprocess.Popen(
        [sys.executable, "-c", _SUBSCRIBER, endpoint],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert sub.stdout is not None and sub.stdin is not None
    sub.stdout.readline()
    loop = new_event_loop(precise=True)
    pooled: dict[str, list[np.ndarray]] = {"off": [], "on": []}
    published = 0
    print(
        f"feedback jitter, {args.seconds:g} s rounds, telemetry 1 kHz {args.encoding} "
        "to a subscriber process"
    )
    print(
        f"{'round':>5} {'telemetry':>9} {'p50 us':>8} {'p99 us':>8} {'max us':>8} "
        f"{'frames':>7} {'records':>8} {'dropped':>7}"
    )
    try:
        loop.run_until_complete(one_round(1.0, None))  # warm-up: JIT compilation, caches
        for r in range(args.rounds):
            for mode in ("off", "on"):
                service = (
                    TelemetryService(params, SessionSpec(connect=(endpoint,)), RobotParams())
                    if mode == "on"
                    else None
                )
                daemon = loop.run_until_complete(one_round(args.seconds, service))
                s = samples_us(daemon)
                pooled[mode].append(s)
                counts = service.telemetry_counters() if service else {}
                published += counts.get("state_sent", 0)
                print(
                    f"{r + 1:>5} {mode:>9} {np.percentile(s, 50):8.1f} "
                    f"{np.percentile(s, 99):8.1f} {s.max():8.1f} {len(s):7d} "
                    f"{counts.get('state_sent', 0):8d} {counts.get('state_dropped', 0):7d}"
                )
                time.sleep(0.2)
    finally:
        loop.close()
        sub.stdin.write("\n")
        sub.stdin.flush()
        received = int(sub.stdout.readline() or 0)
        sub.wait(5)
    off, on = np.concatenate(pooled["off"]), np.concatenate(pooled["on"])
    p99_off, p99_on = np.percentile(off, 99), np.percentile(on, 99)
    print(f"pooled  off: p50 {np.percentile(off, 50):.1f} us  p99 {p99_off:.1f} us")
    print(f"pooled   on: p50 {np.percentile(on, 50):.1f} us  p99 {p99_on:.1f} us")
    print(
        f"added p99: {p99_on - p99_off:+.1f} us (target < 50 us); "
        f"records published {published}, received by the subscriber {received}"
    )
    med, p99 = after_tick_cost_us(replace(params, connect=""))
    print(
        f"after_tick on the loop (snapshot + hand-off to the zenoh thread, no peer): "
        f"median {med:.1f} us, p99 {p99:.1f} us"
    )


if __name__ == "__main__":
    main()
