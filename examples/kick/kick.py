"""Our robot's striker: find the ball by vision, get behind it, and kick it into the goal.

It speaks python-can only: speed commands to the three motor controllers (``MC{n}_Command``)
and kick commands to the kicker board (``Kicker_Command``), both packed by hand from the
boards' DBC, and it reads ``Kicker_Status`` for the light barrier. What it sees comes from
``sense()``: the latest vision frame (the ball in the robot's own frame) and the
self-localisation pose, as the robot's vision and localisation publish them (with omnid:
``omnid/<robot>/vision`` and ``omnid/<robot>/localization`` over zenoh).

Every 10 ms cycle: aim at a point behind the ball on the line from the goal through the ball,
facing the goal; once there, drive through the ball slowly; when the light barrier sees the
ball on the plate and the robot faces the goal, kick. Run against ``omnid run`` with a field:
``python kick.py --channel vcan0`` (vision over zenoh, see ``zenoh_sense``).
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time
from collections.abc import Callable
from typing import Any

import can

CYCLE_S = 0.010
GOAL_X_M, GOAL_Y_M = 11.0, 0.0  #: the centre of the goal we attack (MSL field, +x side)
ROBOT_RADIUS_M, BALL_RADIUS_M = 0.25, 0.11
MAX_SPEED_MPS, MAX_OMEGA_RADPS = 1.5, 3.0
KICK_PULSE_MS = 10.0

# the robot's datasheet: wheels at 60, -60, 180 deg, 0.185 m out, r = 0.04 m, gear 4.8
_ANGLES = (math.radians(60.0), math.radians(-60.0), math.radians(180.0))
_RPM_PER_MPS = 4.8 / 0.04 * 60.0 / (2.0 * math.pi)

COMMAND_ID, KICK_ID, KICKER_STATUS_ID = 0x200, 0x300, 0x301
_COMMAND = struct.Struct("<iBBxx")  # target speed 0.1 rpm, mode, counter
_KICK = struct.Struct("<HBB")  # pulse 0.01 ms; mode | charge << 2 | clear << 3; counter
MODE_SPEED, KICK_NONE, KICK_FLAT = 1, 0, 1

Sense = Callable[[], dict[str, Any]]


def body_to_motor_rpm(vx: float, vy: float, omega: float) -> list[float]:
    """Motor set speeds for a body velocity (robot frame)."""
    return [(-math.sin(a) * vx + math.cos(a) * vy + 0.185 * omega) * _RPM_PER_MPS for a in _ANGLES]


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2.0 * math.pi)


class Striker:
    """The striker's control loop on ``bus``; ``sense()`` gives the latest vision and pose."""

    def __init__(self, bus: can.BusABC, sense: Sense) -> None:
        self.bus = bus
        self.sense = sense
        self.counter = 0
        self.kick_counter = 0
        self.ball_on_plate = False
        self.kicked = False
        self.phase = "approach"
        self.cycles_seeing = 0  #: cycles with a vision frame showing the ball and a pose

    def step(self) -> None:
        """One cycle: read the bus, decide, send the commands."""
        while (msg := self.bus.recv(0.0)) is not None:
            if msg.arbitration_id == KICKER_STATUS_ID and len(msg.data) == 6:
                self.ball_on_plate = bool(msg.data[2] & 0b100)
        seen = self.sense()
        vision, pose = seen.get("vision"), seen.get("localization")
        vx = vy = omega = 0.0
        kick = False
        if pose is not None and vision is not None and vision.get("ball") and not self.kicked:
            self.cycles_seeing += 1
            vx, vy, omega, kick = self._plan(vision["ball"], pose)
        self._send_speeds(vx, vy, omega)
        self._send_kick(kick)

    def _plan(
        self, ball: dict[str, float], pose: dict[str, float]
    ) -> tuple[float, float, float, bool]:
        c, s = math.cos(pose["heading_rad"]), math.sin(pose["heading_rad"])
        bx = pose["x_m"] + c * ball["x_m"] - s * ball["y_m"]  # the ball in the field
        by = pose["y_m"] + s * ball["x_m"] + c * ball["y_m"]
        aim = math.atan2(GOAL_Y_M - by, GOAL_X_M - bx)
        behind = ROBOT_RADIUS_M + BALL_RADIUS_M + (0.25 if self.phase == "approach" else -0.05)
        tx, ty = bx - behind * math.cos(aim), by - behind * math.sin(aim)
        ex, ey = tx - pose["x_m"], ty - pose["y_m"]
        heading_error = _wrap(aim - pose["heading_rad"])
        if self.phase == "approach" and math.hypot(ex, ey) < 0.05 and abs(heading_error) < 0.05:
            self.phase = "push"
        gain = 2.0 if self.phase == "approach" else 1.5
        fx, fy = gain * ex, gain * ey
        speed = math.hypot(fx, fy)
        limit = MAX_SPEED_MPS if self.phase == "approach" else 0.6
        if speed > limit:
            fx, fy = fx * limit / speed, fy * limit / speed
        vx, vy = c * fx + s * fy, -s * fx + c * fy  # into the robot frame
        omega = max(-MAX_OMEGA_RADPS, min(MAX_OMEGA_RADPS, 4.0 * heading_error))
        kick = self.phase == "push" and self.ball_on_plate and abs(heading_error) < 0.1
        return vx, vy, omega, kick

    def _send_speeds(self, vx: float, vy: float, omega: float) -> None:
        self.counter = (self.counter + 1) % 256
        for n, rpm in enumerate(body_to_motor_rpm(vx, vy, omega), start=1):
            data = _COMMAND.pack(round(rpm * 10.0), MODE_SPEED, self.counter)
            self.bus.send(
                can.Message(arbitration_id=COMMAND_ID + n, data=data, is_extended_id=False)
            )

    def _send_kick(self, kick: bool) -> None:
        self.kick_counter = (self.kick_counter + 1) % 256
        pulse, mode = (round(KICK_PULSE_MS * 100), KICK_FLAT) if kick else (0, KICK_NONE)
        data = _KICK.pack(pulse, mode | 1 << 2, self.kick_counter)
        self.bus.send(can.Message(arbitration_id=KICK_ID, data=data, is_extended_id=False))
        if kick:
            self.kicked = True
            self.phase = "done"


def zenoh_sense(robot: str, connect: str) -> Sense:
    """``sense()`` from omnid's zenoh topics ``omnid/<robot>/vision`` and ``.../localization``."""
    import zenoh

    config = zenoh.Config()
    config.insert_json5("connect/endpoints", json.dumps([connect]))
    session = zenoh.open(config)
    latest: dict[str, Any] = {}

    def keep(kind: str) -> Callable[[Any], None]:
        return lambda sample: latest.__setitem__(kind, json.loads(sample.payload.to_bytes()))

    subscribers = [  # kept referenced: a dropped subscriber is undeclared
        session.declare_subscriber(f"omnid/{robot}/{kind}", keep(kind))
        for kind in ("vision", "localization")
    ]
    keep_alive = (session, subscribers)  # closed when dropped: held by the closure
    return lambda: dict(latest) if keep_alive else {}


def _bus_arg(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{text!r}: KEY=VALUE")
    return key, int(value) if value.isdigit() else value


def main(argv: list[str] | None = None) -> int:
    """Play until the kick (or ``--seconds``), print the outcome as JSON; exit 0 if kicked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--channel", default="vcan0")
    parser.add_argument("--interface", default="socketcan")
    parser.add_argument("--bus-arg", type=_bus_arg, action="append", default=[])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--zenoh", default="tcp/127.0.0.1:7448")
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args(argv)
    sense = zenoh_sense(args.robot, args.zenoh)
    with can.Bus(interface=args.interface, channel=args.channel, **dict(args.bus_arg)) as bus:
        striker = Striker(bus, sense)
        end = time.monotonic() + args.seconds
        while time.monotonic() < end and not striker.kicked:
            striker.step()
            time.sleep(CYCLE_S)
    report = {"kicked": striker.kicked, "phase": striker.phase, "seeing": striker.cycles_seeing}
    print(json.dumps(report))
    return 0 if striker.kicked else 1


if __name__ == "__main__":
    sys.exit(main())
