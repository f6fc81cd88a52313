"""Our robot's kinematics, from its datasheet (three omni wheels at 60, -60 and 180 degrees).

Body frame: x forward, y left, omega counter-clockwise. Wheel i rolls along
(-sin a_i, cos a_i) at distance L from the centre; the motor turns G times the wheel.

>>> [round(w, 1) + 0.0 for w in body_to_motor_rpm(0.5, 0.0, 0.0)]
[-496.2, 496.2, 0.0]
>>> [round(v, 6) for v in motor_to_body_mps(body_to_motor_rpm(0.3, -0.2, 0.5))]
[0.3, -0.2, 0.5]
"""

from __future__ import annotations

import math

WHEEL_ANGLES_RAD = (math.radians(60.0), math.radians(-60.0), math.radians(180.0))
WHEEL_DISTANCE_M = 0.185  #: centre to wheel contact
WHEEL_RADIUS_M = 0.04
GEAR_RATIO = 4.8  #: motor turns per wheel turn (gearbox 4.8, belt 1:1)
COUNTS_PER_MOTOR_REV = 2000  #: 500-line encoder, quadrature

_RPM_PER_MPS = GEAR_RATIO / WHEEL_RADIUS_M * 60.0 / (2.0 * math.pi)
_ROWS = [(-math.sin(a), math.cos(a), WHEEL_DISTANCE_M) for a in WHEEL_ANGLES_RAD]


def _inverse3(m: list[tuple[float, float, float]]) -> list[tuple[float, float, float]]:
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    adj = [
        (e * i - f * h, c * h - b * i, b * f - c * e),
        (f * g - d * i, a * i - c * g, c * d - a * f),
        (d * h - e * g, b * g - a * h, a * e - b * d),
    ]
    return [(x / det, y / det, z / det) for x, y, z in adj]


_INVERSE = _inverse3(_ROWS)


def body_to_wheel_mps(vx: float, vy: float, omega: float) -> list[float]:
    """Ground speed of each wheel along its rolling direction, m/s."""
    return [ex * vx + ey * vy + r * omega for ex, ey, r in _ROWS]


def body_to_motor_rpm(vx: float, vy: float, omega: float) -> list[float]:
    """Motor set speeds (rpm at the motor shaft) for a body velocity (m/s, m/s, rad/s)."""
    return [w * _RPM_PER_MPS for w in body_to_wheel_mps(vx, vy, omega)]


def wheel_to_body(wheel_m: list[float]) -> list[float]:
    """Body motion (dx, dy, dtheta) from the three wheels' rolling distances (or speeds)."""
    return [sum(k * w for k, w in zip(row, wheel_m, strict=True)) for row in _INVERSE]


def motor_to_body_mps(motor_rpm: list[float]) -> list[float]:
    """Body velocity from motor speeds, assuming the wheels do not slip."""
    return wheel_to_body([rpm / _RPM_PER_MPS for rpm in motor_rpm])


def counts_to_wheel_m(counts: int) -> float:
    """Rolling distance of a wheel for an encoder count difference at its motor."""
    return counts / COUNTS_PER_MOTOR_REV / GEAR_RATIO * 2.0 * math.pi * WHEEL_RADIUS_M
