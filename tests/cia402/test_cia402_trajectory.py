"""The profile generator of the position modes: laws of a trapezoid, checked step by step."""

from __future__ import annotations

import pytest

from omnid.nodes.cia402.trajectory import Trapezoid, braking_speed

DT = 1e-3


def run(gen: Trapezoid, target: float, v_max: float, accel: float, steps: int) -> list[float]:
    out = []
    for _ in range(steps):
        gen.step(target, v_max, accel, accel, DT)
        out.append(gen.pos)
    return out


@pytest.mark.parametrize(
    ("start", "target", "v_max", "accel"),
    [
        (0.0, 20000.0, 100000.0, 333333.0),  # triangle: never reaches v_max
        (0.0, 200000.0, 50000.0, 333333.0),  # trapezoid with a cruise
        (5000.0, -3000.0, 20000.0, 50000.0),  # negative
        (0.0, 1.0, 50000.0, 333333.0),  # one increment
    ],
)
def test_a_move_lands_exactly_within_its_limits(
    start: float, target: float, v_max: float, accel: float
) -> None:
    gen = Trapezoid()
    gen.reset(start)
    positions = [start, *run(gen, target, v_max, accel, 20000)]
    sign = 1.0 if target > start else -1.0
    steps = [(b - a) / DT for a, b in zip(positions, positions[1:], strict=False)]
    assert positions[-1] == target and gen.at_rest
    assert all(sign * (p - target) <= 0.0 for p in positions)  # never past the target
    assert all(sign * s >= 0.0 for s in steps)  # never backwards
    assert max(abs(s) for s in steps) <= v_max * (1 + 1e-9)
    # the velocity changes by at most accel * dt per period (the landing step aside)
    moving = [s for s in steps if s != 0.0]
    changes = [abs(b - a) for a, b in zip(moving, moving[1:-1], strict=False)]
    assert max(changes, default=0.0) <= accel * DT * (1 + 1e-6)


def test_braking_speed_brakes_by_exactly_one_step_per_period() -> None:
    decel = 300000.0
    v = braking_speed(5000.0, decel, DT)
    distance = 5000.0 - v * DT
    assert braking_speed(distance, decel, DT) == pytest.approx(v - decel * DT, rel=1e-9)
    assert braking_speed(0.0, decel, DT) == 0.0


def test_a_target_nearer_than_the_braking_distance_is_passed_and_approached_again() -> None:
    gen = Trapezoid()
    gen.reset(0.0, 10000.0)  # moving at 10,000 inc/s, braking distance 10000^2 / 2e5 = 500
    positions = run(gen, 100.0, 20000.0, 100000.0, 2000)
    assert max(positions) > 100.0  # passed: the deceleration cannot stop it in time
    assert max(positions) <= 100.0 + 10000.0**2 / (2 * 100000.0)
    assert positions[-1] == 100.0 and gen.at_rest


def test_brake_stops_at_the_deceleration() -> None:
    gen = Trapezoid()
    gen.reset(0.0, -3000.0)
    for _ in range(2):
        gen.brake(100000.0, DT)
    assert gen.vel == pytest.approx(-2800.0)
    for _ in range(40):
        gen.brake(100000.0, DT)
    # 30 periods of 3000 - 100 k inc/s: 43.5 increments
    assert gen.at_rest and gen.pos == pytest.approx(-43.5)
