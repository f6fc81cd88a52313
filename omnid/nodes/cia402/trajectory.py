"""The trapezoidal profile generator of the position modes: position demand one period at a time.

Positions are encoder increments, velocities increments/s, accelerations increments/s^2 (the
drive converts its rpm objects). The generator never passes its target on the way in: it
brakes on the discrete braking curve (:func:`braking_speed`) and lands on the target exactly;
only a target changed to a point closer than the braking distance is passed and approached
again from the other side, as the deceleration limit demands. No I/O.
"""

from __future__ import annotations

import math


class Trapezoid:
    """Position demand ``pos`` and profile velocity ``vel`` of one axis."""

    def __init__(self) -> None:
        self.pos = 0.0
        self.vel = 0.0
        self.step_vel = 0.0  #: the velocity of the last step (the feed-forward)

    def reset(self, pos: float, vel: float = 0.0) -> None:
        """Start from ``pos`` moving at ``vel`` (entering a mode, enabling the drive)."""
        self.pos, self.vel, self.step_vel = float(pos), float(vel), float(vel)

    def shift(self, delta: float) -> None:
        """Move the coordinate origin: the same physical demand reads ``delta`` more."""
        self.pos += delta

    @property
    def at_rest(self) -> bool:
        """Whether the profile stands still."""
        return self.vel == 0.0

    def step(self, target: float, v_max: float, accel: float, decel: float, dt: float) -> None:
        """One period toward ``target`` with speed <= ``v_max`` and the two ramps."""
        rem = target - self.pos
        v = self.vel
        if rem == 0.0 and v == 0.0:
            self.step_vel = 0.0
            return
        if v == 0.0 or (v > 0.0) == (rem > 0.0):
            direction = 1.0 if rem > 0.0 else -1.0
            speed = abs(v)
            if speed > v_max:  # a lowered profile velocity: down at the deceleration
                speed = max(v_max, speed - decel * dt)
            else:
                speed = min(v_max, speed + accel * dt)
            cap = braking_speed(abs(rem), decel, dt)
            if cap >= abs(v) - decel * dt * (1.0 + 1e-6):
                speed = min(speed, cap)  # on the braking curve
            else:  # nearer than the braking distance: brake at the deceleration, pass, return
                speed = abs(v) - decel * dt
            new = direction * speed
            if abs(new) * dt >= abs(rem) and speed <= cap + decel * dt:
                self.pos, self.vel, self.step_vel = target, 0.0, rem / dt
                return
        else:  # moving away from the target: brake first
            new = _toward(v, 0.0, decel * dt)
        self.vel = new
        self.step_vel = new
        self.pos += new * dt

    def brake(self, decel: float, dt: float) -> None:
        """One period of stopping at ``decel`` (halt, no target)."""
        self.vel = _toward(self.vel, 0.0, decel * dt)
        self.step_vel = self.vel
        self.pos += self.vel * dt


def braking_speed(distance: float, decel: float, dt: float) -> float:
    """The speed from which braking by ``decel * dt`` per period stops within ``distance``.

    Solves ``distance = v**2 / (2 decel) + v dt / 2`` (the discrete braking distance), so the
    steps along the curve brake by exactly ``decel * dt`` each.
    """
    return decel * (math.sqrt(dt * dt / 4.0 + 2.0 * distance / decel) - dt / 2.0)


def _toward(value: float, target: float, step: float) -> float:
    if value < target:
        return min(target, value + step)
    return max(target, value - step)
