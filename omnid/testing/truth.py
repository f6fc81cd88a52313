"""Ground truth as typed objects: the telemetry state record with attribute access.

Pure module (no I/O). :meth:`GroundTruth.from_record` takes the JSON-shaped state record of
``omnid/<robot>/state`` (docs/telemetry.md), the same dict in-process and over zenoh:

>>> wheel = {"slip_mps": 0.0, "force_n": 0.0, "normal_force_n": 60.43, "wheel_radps": 0.0,
...          "motor_radps": 0.0, "current_a": 0.0, "voltage_v": 0.0, "temperature_c": 25.0,
...          "encoder_count": 0, "state": "disabled", "errors": 2}
>>> truth = GroundTruth.from_record({"t_s": 1.5, "pose": {"x_m": 2.0, "y_m": 0.0,
...     "heading_rad": 0.0}, "twist": {"vx_mps": 0.0, "vy_mps": 0.0, "omega_radps": 0.0},
...     "wheels": [wheel] * 3})
>>> truth.pose.x_m, truth.wheels[1].state, truth.wheels[1].flags
(2.0, 'disabled', ['command_timeout'])
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class Pose:
    """Chassis pose in the field."""

    x_m: float
    y_m: float
    heading_rad: float

    def distance_to_m(self, x_m: float, y_m: float) -> float:
        """Straight-line distance from this pose to the point (x_m, y_m)."""
        return math.hypot(self.x_m - x_m, self.y_m - y_m)


@dataclass(frozen=True, slots=True)
class Twist:
    """Chassis velocity in its own (rotating) frame."""

    vx_mps: float
    vy_mps: float
    omega_radps: float

    @property
    def speed_mps(self) -> float:
        """Magnitude of the translational velocity."""
        return math.hypot(self.vx_mps, self.vy_mps)


@dataclass(frozen=True, slots=True)
class WheelTruth:
    """One wheel and its controller node at one instant (wheel i is node i + 1)."""

    slip_mps: float
    force_n: float
    normal_force_n: float
    wheel_radps: float
    motor_radps: float
    current_a: float
    voltage_v: float
    temperature_c: float
    encoder_count: int
    state: str  #: node state, lower case: ``boot``, ``disabled``, ``enabled``, ``fault``
    errors: int  #: the Status error flags byte

    @property
    def flags(self) -> list[str]:
        """Names of the error flags set (``current_limit``, ``command_timeout``, ...)."""
        from omnid.protocol import ErrorFlag

        return [f.name.lower() for f in ErrorFlag if f.name and self.errors & f.value]


@dataclass(frozen=True, slots=True)
class BallTruth:
    """The ball in the field: centre position (``z_m`` its height), velocity, spin, and the
    goal it is in (+1 the ``+x`` goal, -1 the other, 0 none)."""

    x_m: float
    y_m: float
    z_m: float
    vx_mps: float
    vy_mps: float
    vz_mps: float
    spin_x_radps: float
    spin_y_radps: float
    in_goal: float

    @property
    def speed_mps(self) -> float:
        """Speed over the floor."""
        return math.hypot(self.vx_mps, self.vy_mps)


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """What the robot really did at simulation time ``t_s``: pose, twist, three wheels, and
    on a field the ball (docs/field.md; None without a world or a ball)."""

    t_s: float
    pose: Pose
    twist: Twist
    wheels: tuple[WheelTruth, WheelTruth, WheelTruth]
    ball: BallTruth | None = None

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> GroundTruth:
        """Build from a state record; unknown keys are ignored, missing ones raise KeyError."""
        wheels = tuple(_build(WheelTruth, w) for w in record["wheels"])
        if len(wheels) != 3:
            raise ValueError(f"a state record has 3 wheels, got {len(wheels)}")
        ball = record.get("ball")
        return cls(
            float(record["t_s"]),
            _build(Pose, record["pose"]),
            _build(Twist, record["twist"]),
            wheels,
            None if ball is None else _build(BallTruth, ball),
        )

    def as_dict(self) -> dict[str, Any]:
        """The record again (JSON-shaped)."""
        return dataclasses.asdict(self)

    def summary(self) -> str:
        """One line for failure messages."""
        p, v = self.pose, self.twist
        wheels = ", ".join(
            f"w{i}: {w.state} errors={w.errors:#04x} slip={w.slip_mps:+.3f}"
            for i, w in enumerate(self.wheels, start=1)
        )
        return (
            f"t={self.t_s:.3f} s pose=({p.x_m:+.4f} m, {p.y_m:+.4f} m, {p.heading_rad:+.4f} rad) "
            f"twist=({v.vx_mps:+.3f}, {v.vy_mps:+.3f} m/s, {v.omega_radps:+.3f} rad/s) {wheels}"
        )


def _build(cls: Any, values: dict[str, Any]) -> Any:
    names = [f.name for f in dataclasses.fields(cls)]
    return cls(**{name: values[name] for name in names})
