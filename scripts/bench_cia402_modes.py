#!/usr/bin/env python3
"""Benchmark of the CiA 402 position modes on simulated time: latency, overshoot, cost.

One robot's physics and its three CANopen drives (``Cia402Bank``), driven frame by frame as the
daemon drives them (SDO requests in, then the physics tick, then the nodes' tick), no bus:

- pp set-point to motion start: controller ticks from the controlword with bit 4's rising edge
  to the first tick whose physics set speed is non-zero, and to the first tick after which the
  true motor speed is non-zero (the issue's bound: <= 2 ticks), over moves from rest at several
  positions and distances;
- pp moves (distance x profile acceleration, profile velocity 3000 rpm): how far the wheel passes
  the target (increments), the largest following error, the ticks to target reached;
- csp: a 12,000-increment ramp over 1 s sent per SYNC at 1, 2 and 10 ms cycles: largest
  following error;
- cost: wall time of one ``Cia402Bank.on_tick`` with three drives moving in pp.

Usage: .venv/bin/python scripts/bench_cia402_modes.py
"""

from __future__ import annotations

import statistics
import struct
import time

from omnid.nodes import DriveView, FirmwareParams
from omnid.nodes.cia402 import Cia402Bank, Cia402Params
from omnid.physics import RobotParams, Robots
from omnid.protocol import CanFrame
from omnid.protocol.files import cia402_eds_text


class Bench:
    """One robot, its three drives booted, operational."""

    def __init__(self) -> None:
        self.params = RobotParams()
        self.robots = Robots(self.params)
        self.view = DriveView(self.robots, 0)
        self.bank = Cia402Bank(
            Cia402Params(), self.view, FirmwareParams(), self.params.controller, cia402_eds_text()
        )
        self.bank.boot(self.t_s)
        self.bank.handle(CanFrame(0x000, b"\x01\x00"), self.t_s)

    @property
    def t_s(self) -> float:
        return float(self.robots.t_s)

    def write(self, node: int, index: int, sub: int, data: bytes) -> None:
        command = {1: 0x2F, 2: 0x2B, 4: 0x23}[len(data)]
        request = bytes([command, index & 0xFF, index >> 8, sub]) + data.ljust(4, b"\0")
        answer = self.bank.handle(CanFrame(0x600 + node, request), self.t_s)
        assert answer and answer[0].data[0] == 0x60, (hex(index), answer)

    def cw(self, node: int, value: int) -> None:
        self.write(node, 0x6040, 0, struct.pack("<H", value))

    def tick(self) -> None:
        self.robots.tick()
        self.bank.on_tick(self.t_s)

    def sync(self) -> None:
        self.bank.handle(CanFrame(0x080, b""), self.t_s)

    def enable(self, node: int, mode: int) -> None:
        self.write(node, 0x6060, 0, bytes([mode]))
        for value in (0x06, 0x07, 0x0F):
            self.cw(node, value)

    def count(self, wheel: int = 0) -> int:
        return int(self.robots.encoder_count[0, wheel])

    def demand(self, wheel: int = 0) -> float:
        return self.bank.nodes[wheel + 1].drive.position.gen.pos

    def status(self, node: int = 1) -> int:
        return self.bank.nodes[node].drive.statusword()


def i32(value: int) -> bytes:
    return struct.pack("<i", value)


def motion_start() -> tuple[list[int], list[int]]:
    """Ticks to the first set speed and to the first true motion, per set-point."""
    to_set, to_motion = [], []
    b = Bench()
    b.enable(1, 1)
    for distance in (5000, -3000, 800, -12000, 20000, 1, -1, 64):
        for _ in range(300):  # from rest
            b.tick()
        b.write(1, 0x607A, 0, i32(distance))
        b.cw(1, 0x005F)  # new set-point, relative, immediately
        first_set = first_motion = None
        for n in range(1, 50):
            b.tick()
            if first_set is None and float(b.robots.target_motor_radps[0, 0]) != 0.0:
                first_set = n
            if first_motion is None and float(b.robots.motor_radps[0, 0]) * distance > 0.0:
                first_motion = n
        b.cw(1, 0x000F)
        to_set.append(first_set or 99)
        to_motion.append(first_motion or 99)
        while not b.status() & 0x0400:
            b.tick()
    return to_set, to_motion


def pp_move(distance: int, accel_rpm_s: int) -> tuple[int, float, int]:
    b = Bench()
    for index, value in ((0x6083, accel_rpm_s), (0x6084, accel_rpm_s), (0x6081, 3000)):
        b.write(1, index, 0, i32(value))
    b.enable(1, 1)
    start = b.count()
    b.write(1, 0x607A, 0, i32(start + distance))
    b.cw(1, 0x001F)
    b.cw(1, 0x000F)
    sign = 1 if distance > 0 else -1
    beyond, following, reached = 0, 0.0, 0
    for n in range(1, 4001):
        b.tick()
        beyond = max(beyond, sign * (b.count() - start - distance))
        following = max(following, abs(b.demand() - b.count()))
        if not reached and b.status() & 0x0400:
            reached = n
    return beyond, following, reached


def csp_ramp(cycle_us: int) -> float:
    b = Bench()
    b.write(1, 0x1006, 0, i32(cycle_us))
    b.enable(1, 8)
    start, worst = b.count(), 0.0
    ticks_per_cycle = max(1, cycle_us // 1000)
    cycles = 1_000_000 // cycle_us
    for k in range(cycles + 100):
        b.write(1, 0x607A, 0, i32(start + 12_000 * min(k, cycles) // cycles))
        b.sync()
        for _ in range(ticks_per_cycle):
            b.tick()
            worst = max(worst, abs(b.demand() - b.count()))
    return worst


def tick_cost(ticks: int = 3000) -> float:
    b = Bench()
    for node in (1, 2, 3):
        b.enable(node, 1)
        b.write(node, 0x607A, 0, i32(40000 * (-1) ** node))
        b.cw(node, 0x001F)
    elapsed = 0.0
    for _ in range(ticks):
        b.robots.tick()
        t0 = time.perf_counter()
        b.bank.on_tick(b.t_s)
        elapsed += time.perf_counter() - t0
    return elapsed / ticks


def main() -> None:
    to_set, to_motion = motion_start()
    print("pp set-point to motion start (controller ticks of 1 ms, 8 set-points):")
    print(f"  to the speed loop's set speed: max {max(to_set)}, median {statistics.median(to_set)}")
    print(f"  to the motor turning (physics): max {max(to_motion)}, median "
          f"{statistics.median(to_motion)}  (bound: 2)")  # fmt: skip
    print("pp moves, profile velocity 3000 rpm (increments; 2000 per motor revolution):")
    print("  distance  accel rpm/s  passes target by  max following error  ticks to reached")
    worst = 0
    for distance in (20000, -7000, 3000, 2000, -1000, 500, -60000):
        for accel in (10000, 2000):
            beyond, following, reached = pp_move(distance, accel)
            worst = max(worst, beyond)
            print(f"  {distance:8d}  {accel:11d}  {beyond:16d}  {following:19.0f}  {reached:16d}")
    print(f"  worst pass: {worst} increments (tests assert <= 64)")
    print("csp, 12,000-increment ramp in 1 s, largest following error (increments):")
    for cycle in (1000, 2000, 10000):
        print(f"  cycle {cycle:5d} us: {csp_ramp(cycle):.0f}")
    print(f"cost: Cia402Bank.on_tick with 3 drives in pp: {tick_cost() * 1e6:.1f} us per tick")


if __name__ == "__main__":
    main()
