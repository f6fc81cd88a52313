"""The vision stand-in and self-localisation: visibility, noise, latency, rate, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import RobotParams, Robots
from omnid.physics.sensors import SensorParams, Sensors
from omnid.physics.world import World
from omnid.physics.world_params import BallParams, FieldParams


def _world(ball: tuple[float, float], b_at: tuple[float, float] = (1.0, 0.0)) -> World:
    p = RobotParams()
    rows = [p, p.replace(**{"robot.start_x_m": b_at[0], "robot.start_y_m": b_at[1]})]
    robots = Robots(rows)
    return World(
        robots,
        FieldParams(preset="msl"),
        BallParams(start_x_m=ball[0], start_y_m=ball[1]),
        names=["a", "b"],
    )


def test_a_robot_in_the_line_of_sight_hides_the_ball_and_one_beside_it_does_not() -> None:
    quiet = SensorParams(vision_noise_m=0.0, vision_noise_per_m=0.0)
    hidden = Sensors(_world((2.5, 0.0)), 0, quiet).vision_frame(0.0)
    assert hidden["ball"] is None and [r["name"] for r in hidden["robots"]] == ["b"]
    seen = Sensors(_world((2.5, 1.0)), 0, quiet).vision_frame(0.0)
    assert seen["ball"]["x_m"] == pytest.approx(2.5) and seen["ball"]["y_m"] == pytest.approx(1.0)
    assert seen["robots"][0]["x_m"] == pytest.approx(1.0)


def test_the_field_of_view_and_the_range_bound_what_is_seen() -> None:
    world = _world((-2.0, 0.0), b_at=(0.0, 3.0))
    front = SensorParams(vision_fov_deg=90.0, vision_noise_m=0.0, vision_noise_per_m=0.0)
    frame = Sensors(world, 0, front).vision_frame(0.0)
    assert frame["ball"] is None and frame["robots"] == []  # behind and beside the camera
    left = SensorParams(vision_fov_deg=90.0, vision_axis_deg=90.0, vision_noise_per_m=0.0)
    assert [r["name"] for r in Sensors(world, 0, left).vision_frame(0.0)["robots"]] == ["b"]
    short = SensorParams(vision_range_m=1.5)
    assert Sensors(world, 0, short).vision_frame(0.0)["ball"] is None


def test_detections_are_in_the_robot_frame_of_a_turned_robot() -> None:
    p = RobotParams().replace(**{"robot.start_heading_deg": 90.0})
    robots = Robots([p, p.replace(**{"robot.start_x_m": 3.0})])
    world = World(robots, FieldParams(preset="msl"), BallParams(start_y_m=2.0))
    quiet = SensorParams(vision_noise_m=0.0, vision_noise_per_m=0.0)
    frame = Sensors(world, 0, quiet).vision_frame(0.0)
    assert frame["ball"]["x_m"] == pytest.approx(2.0) and frame["ball"]["y_m"] == pytest.approx(0)
    assert frame["robots"][0]["y_m"] == pytest.approx(-3.0)


def test_noise_has_the_stated_spread_and_a_seed_repeats_it() -> None:
    world = _world((2.0, 1.0))
    sensors = Sensors(world, 0, SensorParams())
    xs = np.array([sensors.vision_frame(0.0)["ball"]["x_m"] for _ in range(4000)])
    spread = 0.02 + 0.01 * math.hypot(2.0, 1.0)
    assert xs.std() == pytest.approx(spread, rel=0.06) and xs.mean() == pytest.approx(2.0, abs=0.01)
    poses = np.array([sensors.localization_frame(0.0)["heading_rad"] for _ in range(4000)])
    assert poses.std() == pytest.approx(0.01, rel=0.06)
    again = [Sensors(world, 0, SensorParams(seed=7)).vision_frame(0.0) for _ in range(2)]
    other = Sensors(world, 0, SensorParams(seed=8)).vision_frame(0.0)
    assert again[0] == again[1] and other != again[0]


def test_frames_come_at_their_rate_and_leave_after_their_latency() -> None:
    world = _world((2.0, 1.0))
    sensors = Sensors(world, 0, SensorParams(vision_rate_hz=30.0, vision_latency_s=0.05))
    got: list[tuple[float, str, float]] = []
    for k in range(1, 1001):
        t = k / 1000.0
        sensors.step(t)
        got += [(t, kind, frame["t_s"]) for kind, frame in sensors.due(t)]
    vision = [(t, taken) for t, kind, taken in got if kind == "vision"]
    assert len(vision) == 29  # frames taken 0.001..0.95 s, each out 50 ms later
    assert all(t - taken == pytest.approx(0.05, abs=1e-9) for t, taken in vision)
    gaps = np.diff([taken for _, taken in vision])
    assert gaps.max() - gaps.min() <= 0.0011 and gaps.mean() == pytest.approx(1 / 30, abs=1e-3)
    assert sensors.latest["localization"]["t_s"] == pytest.approx(1.0 - 0.03, abs=0.034)


def test_a_polygon_robot_hides_what_its_polygon_covers_not_its_bounding_circle() -> None:
    """b is a thin bar (0.1 x 1.0 m, bounding circle 0.5 m) 1 m ahead: across the sight line it
    hides what is behind it and not what is beside its end; turned along the sight line it
    hides a ball straight behind it, and not one whose sight line passes 1 cm beside its thin
    end though 0.12 m from b's centre (the bounding circle would hide that one)."""
    quiet = SensorParams(vision_noise_m=0.0, vision_noise_per_m=0.0)
    bar = "0.05 -0.5; 0.05 0.5; -0.05 0.5; -0.05 -0.5"

    def frame(ball: tuple[float, float], heading_deg: float = 0.0) -> dict:
        p = RobotParams()
        b = p.replace(
            **{"robot.start_x_m": 1.0, "robot.footprint_polygon_m": bar,
               "robot.start_heading_deg": heading_deg}
        )  # fmt: skip
        robots = Robots([p, b])
        world = World(
            robots, FieldParams(preset="msl"), BallParams(start_x_m=ball[0], start_y_m=ball[1]),
            names=["a", "b"],
        )  # fmt: skip
        return Sensors(world, 0, quiet).vision_frame(0.0)

    assert frame((2.5, 0.0))["ball"] is None
    # the sight line to (2.5, 0.8) passes b's x at y = 0.32: inside the bar's 0.5 half-length
    assert frame((2.5, 0.8))["ball"] is None
    # to (2.5, 1.6) it passes b's x at y = 0.64: beside the bar's end
    assert frame((2.5, 1.6))["ball"] is not None
    assert frame((2.5, 0.0), heading_deg=90.0)["ball"] is None  # end-on
    assert frame((2.5, 0.3), heading_deg=90.0)["ball"] is not None  # beside the thin end
