#!/usr/bin/env python3
"""Cost of the emulated firmware per controller tick and per received frame (default rates).

Prints microseconds per call, medians of repeats. The physics tick is not included (it
advances once before the timed loop and stays put). The second line removes the protocol's
encode to show the firmware's own share.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from omnid.nodes import DriveView, FirmwareParams, NodeBank
from omnid.physics import RobotParams, Robots
from omnid.protocol import CanFrame, load_default_protocol


def _bank() -> NodeBank:
    params = RobotParams()
    robots = Robots(params)
    robots.tick()
    bank = NodeBank(
        load_default_protocol(), DriveView(robots, 0), FirmwareParams(), params.controller
    )
    bank.boot(0.0)
    return bank


def _median_us(fn: Callable[[int], None], calls: int, repeats: int = 7) -> str:
    """Median and best of the repeats, us per call (the best shows the cost on an idle core)."""
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(calls)
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return f"{statistics.median(runs):8.2f} {min(runs):8.2f}"


def _tick_us(bank: NodeBank, null_encode: bool) -> str:
    """on_tick at 1 kHz with a command every 10 ms; optionally without the protocol encode."""
    if null_encode:
        bank.protocol = _NullEncode(bank.protocol)
    state = {"k": 0}

    def ticks(n: int) -> None:
        k = state["k"]
        for i in range(k, k + n):
            t = i * 0.001
            if i % 10 == 0:
                bank.handle(COMMAND, t)
            bank.on_tick(t)
        state["k"] = k + n

    return _median_us(ticks, 10_000)


class _NullEncode:
    """The real protocol with ``encode`` replaced by the identity: isolates the firmware."""

    def __init__(self, proto: object) -> None:
        self._proto = proto

    def encode(self, typed: object) -> object:
        return typed

    def __getattr__(self, name: str) -> object:
        return getattr(self._proto, name)


def main() -> None:
    print("firmware cost, microseconds per call: median and best of 7 repeats")
    print(f"  on_tick at default rates, command every 10 ms  {_tick_us(_bank(), False)}")
    print(f"    of which firmware (protocol encode removed)   {_tick_us(_bank(), True)}")
    bank = _bank()

    def frames(frame: CanFrame) -> Callable[[int], None]:
        def run(n: int) -> None:
            for i in range(n):
                bank.handle(frame, 0.5 + i * 1e-6)

        return run

    for name, frame in [
        ("handle(Command)", COMMAND),
        ("handle(CommandAll)", CanFrame(0x210, bytes.fromhex("e8 03 18 fc 00 00 01 07"))),
        ("handle(Request read kp)", CanFrame(0x601, bytes.fromhex("40 01 00 00 00 00 00 00"))),
        ("handle(foreign 0x123)", CanFrame(0x123, bytes(8))),
        ("handle(wrong DLC)", CanFrame(0x201, bytes(3))),
    ]:
        print(f"  {name:46s} {_median_us(frames(frame), 20_000)}")


COMMAND = CanFrame(0x201, bytes.fromhex("10 27 00 00 01 00 00 00"))

if __name__ == "__main__":
    main()
