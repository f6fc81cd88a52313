"""Polygon footprints as laws: a face rests flush on a wall without turning, a corner hit
turns the robot, momentum is kept between two polygons, a ball bounces off a face by the
face's normal, and the placement checks and the kicker plate follow the polygon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.physics.footprint import parse_polygon
from omnid.physics.world import World, WorldError
from omnid.physics.world_params import BallParams, FieldParams
from omnid.schema import ParameterError
from tests.physics.test_world import at, energy, momentum, slippery, world_velocity

MSL = FieldParams(preset="msl")
#: a 0.5 m square: half-size 0.25, its corners 0.354 m from the centre
SQUARE = "0.25 0.25; -0.25 0.25; -0.25 -0.25; 0.25 -0.25"
WALL_X = MSL.length_m / 2 + MSL.margin_m


def square(p: RobotParams | None = None) -> RobotParams:
    return (p or RobotParams()).replace(**{"robot.footprint_polygon_m": SQUARE})


def test_the_polygon_text_is_checked_and_turned_counter_clockwise() -> None:
    assert parse_polygon("") == ()
    from omnid.physics.params import ChassisParams

    key_doc = ChassisParams.__dataclass_fields__["footprint_polygon_m"].metadata["doc"]
    example = key_doc.split("e.g. ")[1].strip("'")
    assert len(parse_polygon(example)) == 5  # the key's own example parses
    cw = parse_polygon("0.2 -0.2; -0.2 -0.2; -0.2 0.2; 0.2 0.2")
    assert cw == ((0.2, 0.2), (-0.2, 0.2), (-0.2, -0.2), (0.2, -0.2))  # reversed
    for text, match in [
        ("0.2 0; 0 0.2", "2 vertices"),
        ("0.2 0; 0 0.2; -0.2 0; 0 -0.2; 0.05 0.05", "not convex"),
        ("1 1; 2 1; 2 2", "centre"),
        ("0.2 0; 0 0.2; x 0", "vertex 3"),
        ("0.2 0; 0 0.2; -0.2 0; -0.1 0; 0 -0.2", "not convex"),  # collinear
    ]:
        with pytest.raises(ValueError, match=match):
            parse_polygon(text)
    with pytest.raises(ParameterError) as info:
        RobotParams().replace(**{"robot.footprint_polygon_m": "1 1; 2 1; 2 2"}).validate()
    assert info.value.key == "robot.footprint_polygon_m"


def test_a_square_driving_face_on_into_the_wall_rests_flush_without_turning() -> None:
    p = square(RobotParams().replace(**{"robot.normal_forces_n": (55.53, 55.53, 55.53)}))
    robots = Robots(at(p, WALL_X - 1.0, 3.0))
    world = World(robots, MSL, BallParams(present=False))
    robots.mode[:] = MODE_SPEED
    robots.target_motor_radps = body_to_motor_radps(p, 1.5, 0.0, 0.0)
    deepest = 0.0
    for _ in range(200):
        robots.tick(10)
        deepest = max(deepest, robots.x_m[0] + 0.25 - WALL_X)
    assert deepest < 0.002  # 2 mm, the circles' tolerance
    assert robots.x_m[0] + 0.25 == pytest.approx(WALL_X, abs=0.002)  # the face, not a corner
    assert abs(robots.heading_rad[0]) < 1e-3  # two points on the face: no torque
    assert world.contact_force[0, 0] < -10.0  # the wall takes the wheels' push


def test_a_corner_hitting_the_wall_turns_the_robot_and_keeps_it_out() -> None:
    p = slippery(square())
    robots = Robots(at(p, WALL_X - 1.0, 3.0, heading_deg=20.0))
    World(robots, MSL, BallParams(present=False))
    c, s = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    robots.vx_mps, robots.vy_mps = [1.0 * c], [-1.0 * s]  # straight along +x in the field
    reach = 0.25 * (c + s)  # the leading corner's x from the centre
    deepest = 0.0
    for _ in range(1500):
        robots.tick(1)
        h = robots.heading_rad[0]
        corners = max(
            0.25 * (math.cos(h) * sx - math.sin(h) * sy) for sx in (-1, 1) for sy in (-1, 1)
        )
        deepest = max(deepest, robots.x_m[0] + corners - WALL_X)
    assert deepest < 0.002
    assert robots.omega_radps[0] != 0.0 or abs(robots.heading_rad[0] - math.radians(20)) > 0.01
    assert abs(robots.heading_rad[0] - math.radians(20.0)) > 0.02  # the off-centre hit turned it
    assert world_velocity(robots, 0)[0] < 0.0  # and it came back
    assert reach < 0.354


def angular_momentum(robots: Robots) -> float:
    """About the field's origin: r x m v + I omega, summed."""
    out = 0.0
    for i in range(robots.n):
        r = robots.params(i).robot
        v = world_velocity(robots, i)
        out += r.mass_kg * (robots.x_m[i] * v[1] - robots.y_m[i] * v[0])
        out += r.inertia_kg_m2 * robots.omega_radps[i]
    return float(out)


def test_two_free_squares_keep_momentum_and_lose_the_restitution_energy() -> None:
    p = slippery(square())
    robots = Robots([at(p, -1.0), at(p.replace(**{"robot.mass_kg": 30.0}), 0.0, 0.1)])
    world = World(robots, MSL, BallParams(present=False), names=["a", "b"])
    robots.vx_mps = [1.5, 0.0]
    p0, e0, l0 = momentum(robots), energy(robots), angular_momentum(robots)
    robots.tick(1000)
    assert [(e.a, e.b) for e in world.drain_events() if e.kind == "contact"] == [("a", "b")]
    np.testing.assert_allclose(momentum(robots), p0, rtol=0, atol=1e-6 * abs(p0[0]))
    # the contact impulses are internal: the angular momentum about the origin stays too, up to
    # what the push-out moves (two circles in the same run: 0.0016 kg m^2/s of a p0 d of 25.5)
    assert angular_momentum(robots) == pytest.approx(l0, abs=2e-4 * abs(p0[0]))
    assert energy(robots) < e0
    assert world_velocity(robots, 1)[0] > 0.5  # b was pushed
    assert robots.omega_radps[1] != 0.0  # the faces overlap off both centres: both turn


@pytest.mark.parametrize(("heading_deg", "normal_deg"), [(0.0, 0.0), (30.0, 30.0)])
def test_a_ball_bounces_off_a_face_along_the_faces_normal(
    heading_deg: float, normal_deg: float
) -> None:
    """A ball rolling at a face of a square at rest leaves along the mirror of its path in the
    face's normal (the robot is pinned: a heavy robot on a grippy carpet)."""
    heavy = RobotParams().replace(**{"robot.mass_kg": 1e4, "robot.inertia_kg_m2": 1e3})
    n = np.array([math.cos(math.radians(normal_deg)), math.sin(math.radians(normal_deg))])
    t = np.array([-n[1], n[0]])
    # aimed 0.12 m beside the centre: a face sends it back along n, a circle would not
    assert abs(_bounce(heavy, heading_deg, n, t) @ t) > 0.1
    v_out = _bounce(square(heavy), heading_deg, n, t)
    assert v_out @ n > 0.5  # it came back off the face...
    assert abs(v_out @ t) < 1e-6 * np.linalg.norm(v_out)  # ...along n


def _bounce(p: RobotParams, heading_deg: float, n: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The ball's velocity 10 ms after it bounces off robot ``p`` at rest at the origin."""
    robots = Robots(at(p, 0.0, 0.0, heading_deg))
    world = World(robots, MSL, BallParams(start_x_m=2.0))
    start = n * 1.0 + t * 0.12
    v_in = -n * 3.0
    world.place_ball(float(start[0]), float(start[1]), float(v_in[0]), float(v_in[1]))
    v_out = np.zeros(2)
    for _ in range(600):  # until 10 ms after the bounce (the ball slides to rest soon after)
        robots.tick(1)
        b = world.ball()
        v_out = np.array([b["vx_mps"], b["vy_mps"]])
        if v_out @ n > 0.0:
            robots.tick(10)
            b = world.ball()
            v_out = np.array([b["vx_mps"], b["vy_mps"]])
            break
    assert [(e.a, e.b) for e in world.drain_events()] == [("robot0", "ball")]
    return v_out


def test_placement_follows_the_polygon_not_its_bounding_circle() -> None:
    p = square()
    # side by side 0.55 m apart: the squares are 5 cm apart, their bounding circles overlap
    World(Robots([at(p, 0.0, 0.0), at(p, 0.0, 0.55)]), MSL, BallParams(start_x_m=3.0))
    with pytest.raises(WorldError, match="robot0 at .* overlaps robot1"):
        World(Robots([at(p, 0.0, 0.0), at(p, 0.0, 0.45)]), MSL, BallParams(start_x_m=3.0))
    # 0.3 m from the wall face on: free (the circle of 0.354 m would be in the wall)
    World(Robots(at(p, WALL_X - 0.3, 0.0)), MSL, BallParams(start_x_m=0.0))
    with pytest.raises(WorldError, match="outside the boundary"):
        World(Robots(at(p, WALL_X - 0.3, 0.0, 45.0)), MSL, BallParams(start_x_m=0.0))
    # the ball 0.37 m ahead of the centre is free of the face at 0.25 m...
    World(Robots(p), MSL, BallParams(start_x_m=0.37))
    with pytest.raises(WorldError, match="overlaps the ball"):
        World(Robots(at(p, 0.0, 0.0, 45.0)), MSL, BallParams(start_x_m=0.37))  # ...not a corner


def test_the_kicker_plate_sits_at_the_polygons_front() -> None:
    p = RobotParams().replace(
        **{"robot.footprint_polygon_m": "0.15 0.2; -0.25 0.2; -0.25 -0.2; 0.15 -0.2"}
    )
    rb = BallParams().radius_m
    world = World(Robots(p), MSL, BallParams(start_x_m=0.15 + rb + 0.005))
    assert world.front_m(0) == pytest.approx(0.15)
    assert world.kick_zone(0)
    world.place_ball(0.25 + rb + 0.02, 0.0)  # where a circle's plate would be: too far
    assert not world.kick_zone(0)


@pytest.mark.parametrize("heading_deg", [0.0, 20.0, 45.0])
@pytest.mark.parametrize("target", ["box", "circle", "net", "round robot"])
def test_a_square_never_sinks_into_a_box_a_circle_a_net_or_a_round_robot(
    target: str, heading_deg: float
) -> None:
    obstacles = {"box": "box 1.0 0.1 0.4 0.6 10", "circle": "circle 1.0 0.1 0.3"}
    field = FieldParams(preset="msl", obstacles=obstacles.get(target, ""))
    p = slippery(square())
    x0, y0 = 0.0, 0.0
    rows = [at(p, x0, y0, heading_deg)]
    if target == "net":  # the +x goal's +y side net, approached from inside the field along +x
        x0, y0 = MSL.length_m / 2 - 1.0, MSL.goal_width_m / 2 + 0.3
        rows = [at(p, x0, y0, heading_deg)]
    if target == "round robot":
        rows.append(at(slippery(RobotParams()), 1.0, 0.1))
    robots = Robots(rows)
    world = World(robots, field, BallParams(present=False))
    robots.vx_mps = [2.0 * math.cos(math.radians(-heading_deg))] + [0.0] * (len(rows) - 1)
    robots.vy_mps = [2.0 * math.sin(math.radians(-heading_deg))] + [0.0] * (len(rows) - 1)
    deepest = 0.0
    for _ in range(1200):
        robots.tick(1)
        me = world._shape(robots.x_m[0], robots.y_m[0], robots.heading_rad[0], 0.354, 0)
        if target == "round robot":
            other = world._shape(robots.x_m[1], robots.y_m[1], 0.0, 0.25, None)
            deepest = max(deepest, world._depth(me, other, None))
        else:
            for k in range(int(world._NOBS[0])):
                deepest = max(deepest, world._depth(me, None, world._OB[0, k]))
    assert deepest < 0.002  # the stated tolerance
    events = [e for e in world.drain_events() if e.kind == "contact"]
    assert events, "it never touched"
    assert world_velocity(robots, 0)[0] < 2.0 - 0.3  # it was stopped or turned


def test_polygon_worlds_rerun_bit_identically_and_threads_equal_the_serial_loop() -> None:
    def run(serial: bool) -> np.ndarray:
        p = square()
        rows = [at(p, -1.0, 0.0, 15.0), at(p, 0.2, 0.15, -10.0)] * 2
        robots = Robots(rows)
        world = World(robots, MSL, BallParams(start_x_m=2.0), starts=[0, 2, 4])
        robots.mode[:] = MODE_SPEED
        robots.target_motor_radps = body_to_motor_radps(p, 2.0, 0.0, 1.0)
        from numba import get_num_threads, set_num_threads

        before = get_num_threads()
        set_num_threads(1 if serial else before)
        try:
            robots.tick(1500)
        finally:
            set_num_threads(before)
        assert [e for e in world.drain_events() if e.kind == "contact"]
        return np.concatenate([robots._S.ravel(), world.ball_state().ravel()])

    a = run(False)
    assert np.array_equal(a, run(False))
    assert np.array_equal(a, run(True))
