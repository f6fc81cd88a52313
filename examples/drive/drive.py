"""Our robot's drive program: body velocity in, motor commands out, odometry from encoders.

It speaks to the three motor controllers over CAN with python-can only (frame layouts from the
boards' DBC, packed by hand): every 10 ms cycle it reads what the controllers sent, integrates
the odometry from the encoder counts, checks the controllers, and sends one command per
controller. It stops the robot (brake) when a controller reports a fault or an encoder fault, or
when a controller's feedback stops. Time comes from ``clock`` (``time.monotonic`` on the robot),
so the same program runs against a simulator that owns time.

Run on the robot (or against ``omnid run``): ``python drive.py --channel vcan0 --distance 2``.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import can
from kinematics import body_to_motor_rpm, counts_to_wheel_m, wheel_to_body

CYCLE_S = 0.010  #: control cycle: commands at 100 Hz
FEEDBACK_TIMEOUT_S = 0.030  #: no feedback from a controller for this long: stop
NODES = (1, 2, 3)

# the boards' frames (0x200+n command, 0x180+n feedback, 0x280+n status, 0x080 sync)
COMMAND_ID, FEEDBACK_ID, STATUS_ID, SYNC_ID = 0x200, 0x180, 0x280, 0x080
MODE_OFF, MODE_SPEED, MODE_BRAKE = 0, 1, 2
STATE_DISABLED, STATE_ENABLED, STATE_FAULT = 1, 2, 3
ERROR_COMMAND_TIMEOUT = 1 << 1
ERROR_ENCODER = 1 << 5
_COMMAND = struct.Struct("<iBBxx")  # target speed 0.1 rpm, mode, counter
_FEEDBACK = struct.Struct("<ihh")  # encoder count, speed rpm, current mA
_STATUS = struct.Struct("<BBhHbB")  # state, errors, voltage mV, supply mV, temp degC, counter


@dataclass
class Odometry:
    """Pose from the encoders, in the frame the robot started in."""

    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0

    def integrate(self, wheel_m: list[float]) -> None:
        """Add one cycle's wheel rolling distances (midpoint heading)."""
        dx, dy, dtheta = wheel_to_body(wheel_m)
        mid = self.heading_rad + dtheta / 2.0
        self.x_m += dx * math.cos(mid) - dy * math.sin(mid)
        self.y_m += dx * math.sin(mid) + dy * math.cos(mid)
        self.heading_rad += dtheta


@dataclass
class NodeView:
    """What we last heard from one controller."""

    count: int | None = None
    state: int | None = None
    errors: int = 0
    last_feedback_s: float | None = None


class DriveProgram:
    """The drive software (see the module doc). Call :meth:`step` every 10 ms."""

    def __init__(
        self,
        bus: can.BusABC,
        clock: Callable[[], float] = time.monotonic,
        max_speed_mps: float = 0.5,
        max_accel_mps2: float = 0.5,
        max_decel_mps2: float | None = None,
    ) -> None:
        self.bus = bus
        self.clock = clock
        self.max_speed_mps = max_speed_mps
        self.max_accel_mps2 = max_accel_mps2
        self.max_decel_mps2 = max_accel_mps2 if max_decel_mps2 is None else max_decel_mps2
        self.odometry = Odometry()
        self.nodes = {n: NodeView() for n in NODES}
        self.counters = dict.fromkeys(NODES, 0)
        self.velocity = (0.0, 0.0, 0.0)  #: commanded body velocity
        self.goal_x_m: float | None = None
        self.stopped: str | None = None  #: why the robot was stopped, None while driving
        self.started_s = clock()
        self.cycles = 0

    # -- what the robot is asked to do ---------------------------------------------------------

    def drive_to(self, x_m: float) -> None:
        """Drive straight ahead until the odometry reads ``x_m``."""
        self.goal_x_m = x_m

    def at_goal(self) -> bool:
        """Whether the goal is reached and the robot stands still."""
        return (
            self.goal_x_m is not None
            and abs(self.goal_x_m - self.odometry.x_m) < 0.002
            and abs(self.velocity[0]) < 1e-9
        )

    # -- the 10 ms cycle ------------------------------------------------------------------------

    def step(self) -> None:
        """Read the bus, update odometry, check the controllers, send the commands."""
        now = self.clock()
        self._read(now)
        self._check(now)
        self._plan()
        self._command()
        self.cycles += 1

    def _read(self, now: float) -> None:
        wheel_m = [0.0, 0.0, 0.0]
        while (msg := self.bus.recv(timeout=0.0)) is not None:
            node = msg.arbitration_id & 0x7F
            if node not in self.nodes or msg.is_extended_id:
                continue
            view = self.nodes[node]
            base = msg.arbitration_id - node
            if base == FEEDBACK_ID and len(msg.data) == 8:
                count = _FEEDBACK.unpack(bytes(msg.data))[0]
                if view.count is not None:
                    delta = (count - view.count + 2**31) % 2**32 - 2**31  # int32 wrap
                    wheel_m[node - 1] += counts_to_wheel_m(delta)
                view.count = count
                view.last_feedback_s = now
            elif base == STATUS_ID and len(msg.data) == 8:
                view.state, view.errors = _STATUS.unpack(bytes(msg.data))[:2]
        self.odometry.integrate(wheel_m)

    def _check(self, now: float) -> None:
        if self.stopped is not None:
            return
        for n, view in self.nodes.items():
            if view.state == STATE_FAULT:
                self.stop(f"controller {n} in fault (errors {view.errors:#04x})")
            elif view.errors & ERROR_ENCODER:
                self.stop(f"controller {n} reports an encoder fault")
            elif (
                view.last_feedback_s is not None and now - view.last_feedback_s > FEEDBACK_TIMEOUT_S
            ):
                self.stop(f"no feedback from controller {n} for {now - view.last_feedback_s:.3f} s")
            elif view.last_feedback_s is None and now - self.started_s > FEEDBACK_TIMEOUT_S:
                self.stop(f"controller {n} never sent feedback")
            if self.stopped is not None:
                return

    def _plan(self) -> None:
        """Trapezoid towards the goal: accelerate, cruise, brake to stand on it."""
        if self.stopped is not None or self.goal_x_m is None:
            self.velocity = (0.0, 0.0, 0.0)
            return
        remaining = self.goal_x_m - self.odometry.x_m
        v = self.velocity[0]
        reachable = math.sqrt(2.0 * self.max_decel_mps2 * abs(remaining))
        want = math.copysign(min(self.max_speed_mps, reachable), remaining)
        up, down = self.max_accel_mps2 * CYCLE_S, self.max_decel_mps2 * CYCLE_S
        v = min(max(want, v - down), v + up) if v >= 0 else min(max(want, v - up), v + down)
        if abs(remaining) < 0.002 and abs(v) <= max(up, down):
            v = 0.0
        self.velocity = (v, 0.0, 0.0)

    def _command(self) -> None:
        mode = MODE_BRAKE if self.stopped is not None else MODE_SPEED
        rpm = body_to_motor_rpm(*self.velocity) if self.stopped is None else [0.0] * 3
        for n in NODES:
            self.counters[n] = (self.counters[n] + 1) % 256
            data = _COMMAND.pack(round(rpm[n - 1] * 10.0), mode, self.counters[n])
            self.bus.send(
                can.Message(arbitration_id=COMMAND_ID + n, data=data, is_extended_id=False)
            )

    def stop(self, reason: str) -> None:
        """Brake and stay stopped."""
        self.stopped = reason
        self.velocity = (0.0, 0.0, 0.0)

    def report(self) -> dict[str, object]:
        """What the program knows, for logs and tests."""
        o = self.odometry
        return {"x_m": o.x_m, "y_m": o.y_m, "heading_rad": o.heading_rad, "stopped": self.stopped}


class SyncClock:
    """Time for a simulator in lockstep: we are the bus's SYNC producer (one Sync per ms)."""

    def __init__(self, bus: can.BusABC, period_s: float = 0.001) -> None:
        self.bus = bus
        self.period_s = period_s
        self.t_s = 0.0
        self._sync = can.Message(arbitration_id=SYNC_ID, data=b"", is_extended_id=False)

    def __call__(self) -> float:
        return self.t_s

    def advance(self, seconds: float) -> None:
        """Send the Syncs of ``seconds``; the feedback they cause is read by the next step."""
        for _ in range(round(seconds / self.period_s)):
            self.bus.send(self._sync)
        self.t_s += seconds


class LockstepBus:
    """The bus in ``--sync`` mode: after each cycle's Syncs, wait for the feedback they cause.

    Against a simulator in lockstep, each Sync makes every controller send one feedback frame;
    waiting for all of them (over TCP or a slow machine they take a while) means the next cycle
    reads the state of its own instant rather than a stale one.
    """

    def __init__(self, bus: can.BusABC, timeout_s: float = 2.0) -> None:
        self.bus = bus
        self.timeout_s = timeout_s
        self._held: list[can.Message] = []

    def send(self, msg: can.Message) -> None:
        self.bus.send(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """Held frames first, then the bus."""
        return self._held.pop(0) if self._held else self.bus.recv(timeout)

    def await_feedback(self, syncs: int) -> int:
        """Hold frames until ``syncs`` feedback frames per controller arrived; how many did."""
        want = syncs * len(NODES)
        seen = 0
        deadline = time.monotonic() + self.timeout_s
        while seen < want and (left := deadline - time.monotonic()) > 0:
            msg = self.bus.recv(left)
            if msg is None:
                break
            self._held.append(msg)
            if msg.arbitration_id - FEEDBACK_ID in NODES and not msg.is_extended_id:
                seen += 1
        return seen


def _bus_arg(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{text!r}: KEY=VALUE")
    return key, int(value) if value.isdigit() else value


def main(argv: list[str] | None = None) -> int:
    """Drive to ``--distance`` metres and print the odometry as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interface", default="socketcan")
    ap.add_argument("--channel", default="can0")
    ap.add_argument(
        "--bus-arg",
        type=_bus_arg,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="more can.Bus arguments (e.g. host=127.0.0.1 port=29536 for socketcand)",
    )
    ap.add_argument("--distance", type=float, default=1.0, help="metres straight ahead")
    ap.add_argument("--timeout", type=float, default=20.0, help="give up after this long, s")
    ap.add_argument("--sync", action="store_true", help="produce lockstep Sync frames (simulator)")
    args = ap.parse_args(argv)
    kwargs = dict(args.bus_arg)
    with can.Bus(interface=args.interface, channel=args.channel, **kwargs) as raw:
        bus = LockstepBus(raw) if args.sync else raw
        sync = SyncClock(raw) if args.sync else None
        drive = DriveProgram(bus, clock=sync or time.monotonic)
        drive.drive_to(args.distance)
        deadline = drive.clock() + args.timeout
        next_s = time.monotonic()
        while not drive.at_goal() and drive.stopped is None and drive.clock() < deadline:
            drive.step()
            if sync is not None and isinstance(bus, LockstepBus):
                sync.advance(CYCLE_S)
                bus.await_feedback(round(CYCLE_S / sync.period_s))
            else:
                next_s += CYCLE_S
                time.sleep(max(0.0, next_s - time.monotonic()))
        print(json.dumps(drive.report()))
    return 0 if drive.stopped is None and drive.at_goal() else 1


if __name__ == "__main__":
    sys.exit(main())
