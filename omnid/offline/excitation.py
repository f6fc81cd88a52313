"""The identification manoeuvre of ``omnid excite``: steps, ramps and chirps per wheel and per body
direction, as motor set speeds at a fixed command period, within speed limits; pure.

Every segment is one *pattern* on one *axis*: a wheel alone (``wheel1..3``, the others at 0) or a
body direction (``vx``, ``vy``, ``omega``, turned into the three motor speeds by the inverse
kinematics). A pattern is a shape in [-1, 1] times the axis's amplitude, the largest one for which
every command respects all three limits at once (motor speed, body speed and yaw rate, the body
velocity of a wheel axis from the forward kinematics), so no command can exceed a limit.
Each shape returns the robot to rest and roughly to where it started (equal time forward and
back) and ends with a rest of zero commands:

- ``step``: +1 for 30 % of the segment, -1 for 30 %, then 0 (a doublet: two steps each way);
- ``ramp``: a triangle 0 -> +1 -> -1 -> 0 over 60 %, then 0 (slow speed changes: friction);
- ``chirp``: sin of a linear frequency sweep over 80 %, then 0; its end frequency is rounded so
  that the sweep holds a whole number of cycles and ends at 0.

Segments run pattern by pattern (all steps first), so a manoeuvre cut short still excites every
axis. The whole manoeuvre lasts at most ``duration_s``, shared equally among the segments.

>>> from omnid.physics import RobotParams
>>> plan = design(RobotParams(), ExcitationLimits(duration_s=18.0))
>>> len(plan.segments), plan.segments[0], plan.motor_radps.shape
(18, Segment(pattern='step', axis='wheel1', start_s=0.0, end_s=1.0), (1800, 3))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from omnid.errors import UsageError
from omnid.physics import RobotParams, body_to_motor_radps, motor_to_body

#: the patterns, in the order they run
PATTERNS: tuple[str, ...] = ("step", "ramp", "chirp")
#: the axes, in the order they run within a pattern
AXES: tuple[str, ...] = ("wheel1", "wheel2", "wheel3", "vx", "vy", "omega")
#: the shortest segment allowed, s (a step then lasts 0.06 s each way)
MIN_SEGMENT_S = 0.2
RPM_PER_RADPS = 60.0 / (2.0 * math.pi)

_STEP_S, _RAMP_S, _CHIRP_S = 0.6, 0.6, 0.8  # active share of a segment per pattern


@dataclass(frozen=True)
class ExcitationLimits:
    """The bounds of a manoeuvre: every command stays within all three speed limits."""

    max_motor_rpm: float = 1000.0  # at the motor shaft, each wheel
    max_speed_mps: float = 0.5  # body translation, any direction
    max_yaw_rate_radps: float = 1.5
    duration_s: float = 60.0  # the whole manoeuvre, rests included
    period_s: float = 0.01  # one command per wheel every period
    chirp_start_hz: float = 0.2
    chirp_end_hz: float = 3.0

    def validate(self) -> None:
        """Raise :class:`UsageError` for a non-positive limit or a chirp that sweeps down."""
        for name in ("max_motor_rpm", "max_speed_mps", "max_yaw_rate_radps", "duration_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise UsageError(f"{name} must be a positive number, got {value!r}")
        if not (math.isfinite(self.period_s) and 1e-4 <= self.period_s <= 0.1):
            raise UsageError(f"period_s must be within 0.0001..0.1 s, got {self.period_s!r}")
        if not 0.0 < self.chirp_start_hz < self.chirp_end_hz:
            raise UsageError(
                "the chirp must sweep up from a positive frequency: 0 < chirp_start_hz < "
                f"chirp_end_hz, got {self.chirp_start_hz!r}, {self.chirp_end_hz!r}"
            )

    @property
    def max_motor_radps(self) -> float:
        """The motor speed limit in rad/s."""
        return self.max_motor_rpm / RPM_PER_RADPS


@dataclass(frozen=True)
class Segment:
    """One pattern on one axis, from ``start_s`` to ``end_s`` of the manoeuvre."""

    pattern: str
    axis: str
    start_s: float
    end_s: float


@dataclass(frozen=True, eq=False)
class Excitation:
    """A designed manoeuvre: row k of ``motor_radps`` is the set speed of each wheel's motor
    (rad/s, wheels 1..3) commanded at ``k * period_s``."""

    period_s: float
    motor_radps: NDArray[np.float64] = field(repr=False)
    segments: tuple[Segment, ...]

    @property
    def t_s(self) -> NDArray[np.float64]:
        """The time of each command row, s."""
        return np.arange(len(self.motor_radps), dtype=np.float64) * self.period_s

    @property
    def motor_rpm(self) -> NDArray[np.float64]:
        """``motor_radps`` in rpm (the DBC's unit)."""
        return self.motor_radps * RPM_PER_RADPS

    @property
    def duration_s(self) -> float:
        """Commands times period, s."""
        return len(self.motor_radps) * self.period_s


def axis_direction(params: RobotParams, limits: ExcitationLimits, axis: str) -> NDArray[np.float64]:
    """The motor speeds (3,) of ``axis`` at its full amplitude: the largest multiple of the axis's
    unit vector within every limit."""
    if axis.startswith("wheel"):
        unit = np.zeros(3)
        unit[int(axis[-1]) - 1] = 1.0
    else:
        body = {"vx": (1.0, 0.0, 0.0), "vy": (0.0, 1.0, 0.0), "omega": (0.0, 0.0, 1.0)}[axis]
        unit = body_to_motor_radps(params, *body)
    vx, vy, omega = motor_to_body(params, unit)
    bounds = [limits.max_motor_radps / float(np.max(np.abs(unit)))]
    if math.hypot(vx, vy) > 1e-12:
        bounds.append(limits.max_speed_mps / math.hypot(vx, vy))
    if abs(omega) > 1e-12:
        bounds.append(limits.max_yaw_rate_radps / abs(omega))
    return np.asarray(min(bounds) * (1.0 - 1e-9) * unit, dtype=np.float64)  # strictly within


def shape(
    pattern: str, t_s: NDArray[np.float64], length_s: float, limits: ExcitationLimits
) -> NDArray[np.float64]:
    """The pattern's value in [-1, 1] at times ``t_s`` from the start of a segment."""
    u = t_s / length_s
    if pattern == "step":
        half = _STEP_S / 2
        return np.where(u < half, 1.0, np.where(u < _STEP_S, -1.0, 0.0))
    if pattern == "ramp":
        q = _RAMP_S / 4  # rise 0 -> 1 in q, fall 1 -> -1 in 2q, rise -1 -> 0 in q
        tri = np.where(u < q, u / q, np.where(u < 3 * q, 2.0 - u / q, u / q - 4.0))
        return np.where(u < _RAMP_S, tri, 0.0)
    if pattern == "chirp":
        sweep_s = _CHIRP_S * length_s
        f0 = limits.chirp_start_hz
        cycles = max(1, round((f0 + limits.chirp_end_hz) / 2 * sweep_s))
        f1 = max(2 * cycles / sweep_s - f0, f0)
        phase = 2 * np.pi * (f0 * t_s + (f1 - f0) * t_s**2 / (2 * sweep_s))
        return np.where(t_s < sweep_s, np.sin(phase), 0.0)
    raise UsageError(f"unknown pattern {pattern!r}; known: {', '.join(PATTERNS)}")


def design(
    params: RobotParams,
    limits: ExcitationLimits,
    patterns: Sequence[str] = PATTERNS,
    axes: Sequence[str] = AXES,
) -> Excitation:
    """The manoeuvre: each pattern on each axis, ``limits.duration_s`` in all."""
    limits.validate()
    for name, given, known in (("pattern", patterns, PATTERNS), ("axis", axes, AXES)):
        unknown = [x for x in given if x not in known]
        if unknown or not given:
            raise UsageError(f"unknown or no {name} {unknown}; known: {', '.join(known)}")
    count = len(patterns) * len(axes)
    per_segment = math.floor(limits.duration_s / limits.period_s / count + 1e-9)
    if per_segment * limits.period_s < MIN_SEGMENT_S:
        raise UsageError(
            f"{limits.duration_s:g} s for {count} segments is under {MIN_SEGMENT_S:g} s each: "
            f"give at least {count * MIN_SEGMENT_S:g} s, or fewer patterns or axes"
        )
    length_s = per_segment * limits.period_s
    local_s = np.arange(per_segment, dtype=np.float64) * limits.period_s
    rows: list[NDArray[np.float64]] = []
    segments: list[Segment] = []
    for pattern in patterns:
        values = shape(pattern, local_s, length_s, limits)
        for axis in axes:
            start_s = len(segments) * length_s
            segments.append(Segment(pattern, axis, start_s, start_s + length_s))
            rows.append(values[:, None] * axis_direction(params, limits, axis)[None, :])
    return Excitation(limits.period_s, np.concatenate(rows), tuple(segments))
