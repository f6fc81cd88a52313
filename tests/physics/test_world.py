"""The world's physics as laws: collisions, the ball on the floor, kicks, walls, goals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnid.physics import MODE_SPEED, RobotParams, Robots, body_to_motor_radps
from omnid.physics import layout as L
from omnid.physics.kicker import charged_voltage_v, kick_speed_mps, pulse
from omnid.physics.world import World, WorldError, _static_distance_py
from omnid.physics.world_params import BallParams, FieldParams, KickerParams
from omnid.schema import ParameterError

MSL = FieldParams(preset="msl")
FAR = {"ball.start_x_m": 0.0}


def at(p: RobotParams, x: float, y: float = 0.0, heading_deg: float = 0.0) -> RobotParams:
    return p.replace(
        **{"robot.start_x_m": x, "robot.start_y_m": y, "robot.start_heading_deg": heading_deg}
    )


def slippery(p: RobotParams) -> RobotParams:
    """Wheels that hardly touch the floor: the chassis is a free body."""
    return p.replace(**{"friction.mu_max": 1e-9, "drivetrain.bearing_friction_nm": 0.0})


def world_velocity(robots: Robots, i: int) -> np.ndarray:
    c, s = math.cos(robots.heading_rad[i]), math.sin(robots.heading_rad[i])
    vx, vy = robots.vx_mps[i], robots.vy_mps[i]
    return np.array([c * vx - s * vy, s * vx + c * vy])


def momentum(robots: Robots) -> np.ndarray:
    return sum(robots.params(i).robot.mass_kg * world_velocity(robots, i) for i in range(robots.n))


def energy(robots: Robots) -> float:
    out = 0.0
    for i in range(robots.n):
        r = robots.params(i).robot
        v = world_velocity(robots, i)
        out += 0.5 * r.mass_kg * float(v @ v) + 0.5 * r.inertia_kg_m2 * robots.omega_radps[i] ** 2
    return out


def free_pair(y_offset: float = 0.0, mass_b: float = 17.0) -> tuple[Robots, World]:
    p = slippery(RobotParams())
    robots = Robots([at(p, -1.0, y_offset), at(p.replace(**{"robot.mass_kg": mass_b}), 0.0)])
    world = World(robots, MSL, BallParams(present=False), names=["a", "b"])
    robots.vx_mps = [1.5, 0.0]
    return robots, world


def test_free_head_on_collision_keeps_momentum_and_loses_the_restitution_energy() -> None:
    robots, world = free_pair()
    p0, e0 = momentum(robots), energy(robots)
    robots.tick(1000)
    events = [e for e in world.drain_events() if e.kind == "contact"]
    assert [(e.a, e.b) for e in events] == [("a", "b")]
    np.testing.assert_allclose(momentum(robots), p0, rtol=0, atol=1e-6 * abs(p0[0]))
    e = MSL.robot_restitution
    # equal masses, head on: the kinetic energy keeps (1 + e^2) / 2
    assert energy(robots) / e0 == pytest.approx((1 + e * e) / 2, rel=2e-3)
    va, vb = world_velocity(robots, 0)[0], world_velocity(robots, 1)[0]
    assert (vb - va) / 1.5 == pytest.approx(e, rel=2e-3)


def test_oblique_collision_of_unequal_robots_keeps_linear_momentum_and_spins_them() -> None:
    robots, world = free_pair(y_offset=0.3, mass_b=30.0)
    p0 = momentum(robots)
    robots.tick(1000)
    np.testing.assert_allclose(momentum(robots), p0, rtol=0, atol=1e-6 * np.abs(p0).max())
    assert abs(world_velocity(robots, 1)[1]) > 0.01  # b is pushed sideways
    assert robots.omega_radps[0] != 0.0  # contact friction turns them
    assert energy(robots) < 0.5 * 17.0 * 1.5**2


def _ball_world(ball: BallParams, x: float = 0.0, **place: float) -> World:
    robots = Robots(at(RobotParams(), -8.0))
    world = World(robots, MSL, ball)
    world.place_ball(x, 0.0, **place)
    return world


def _ball_speed(world: World) -> float:
    b = world.ball()
    return math.hypot(b["vx_mps"], b["vy_mps"])


@pytest.mark.parametrize("ratio", [2.0 / 3.0, 2.0 / 5.0])
def test_a_ball_launched_without_spin_rolls_at_v0_over_one_plus_the_inertia_ratio(
    ratio: float,
) -> None:
    world = _ball_world(BallParams(rolling_resistance=0.0, inertia_ratio=ratio), x=-3.0, vx_mps=5.0)
    world.robots.tick(1500)
    assert _ball_speed(world) == pytest.approx(5.0 / (1.0 + ratio), rel=1e-9)
    b = world.ball()
    assert b["spin_y_radps"] * 0.11 == pytest.approx(b["vx_mps"], rel=1e-12)  # rolls


def test_a_rolling_ball_decelerates_at_rolling_resistance_times_g() -> None:
    ball = BallParams(rolling_resistance=0.05)
    world = _ball_world(ball, x=-6.0, vx_mps=4.0)
    world.robots.tick(1000)  # slides for (4 / 0.4 g) / 2.5 = 0.4 s, then rolls
    v1 = _ball_speed(world)
    world.robots.tick(1000)
    v2 = _ball_speed(world)
    assert (v1 - v2) / 1.0 == pytest.approx(0.05 * ball.gravity_mps2, rel=0.02)


def test_a_chip_kicked_ball_flies_the_ballistic_time_and_bounces_with_restitution() -> None:
    ball = BallParams(floor_restitution=0.5)
    world = _ball_world(ball, x=-5.0, vx_mps=3.0, vz_mps=4.0)
    heights, speeds = [], []
    for _ in range(2000):
        world.robots.tick(1)
        b = world.ball()
        heights.append(b["z_m"] - ball.radius_m)
        speeds.append(b["vz_mps"])
    z = np.array(heights)
    first = int(np.argmax(z[1:] <= 0.0)) + 1  # the first landing, in ticks
    assert first / 1000.0 == pytest.approx(2 * 4.0 / ball.gravity_mps2, abs=2e-3)
    assert speeds[first] == pytest.approx(0.5 * 4.0, rel=0.01)  # vz up after the bounce
    assert z.max() == pytest.approx(4.0**2 / (2 * ball.gravity_mps2), rel=0.01)


def _kick_rig(ball_x: float) -> tuple[Robots, World]:
    robots = Robots(at(RobotParams(), 0.0))
    world = World(robots, MSL, BallParams(start_x_m=ball_x), names=["k"])
    return robots, world


def test_capacitor_charges_at_constant_power_and_a_pulse_discharges_it_through_the_coil() -> None:
    k = KickerParams()
    full = 0.5 * k.capacitance_f * k.max_voltage_v**2
    half_time = 0.5 * full / k.charger_power_w
    v = charged_voltage_v(k, 0.0, half_time)
    assert 0.5 * k.capacitance_f * v**2 == pytest.approx(full / 2, rel=1e-12)
    assert charged_voltage_v(k, v, 10 * half_time) == k.max_voltage_v
    tau = k.coil_resistance_ohm * k.capacitance_f
    released, after = pulse(k, 400.0, tau)
    assert after == pytest.approx(400.0 / math.e)
    assert released == pytest.approx(full * (1 - math.exp(-2.0)))


def test_a_ball_on_the_plate_leaves_at_the_kick_speed_and_one_off_it_does_not_move() -> None:
    r, rb = 0.25, 0.11
    robots, world = _kick_rig(r + rb + 0.002)
    assert world.kick_zone(0)
    energy_j = 200.0
    speed = world.kick(0, energy_j)
    expected = math.sqrt(2 * KickerParams().efficiency * energy_j / 0.43)
    assert speed == pytest.approx(expected) == kick_speed_mps(KickerParams(), energy_j, 0.43)
    assert world.ball()["vx_mps"] == pytest.approx(expected)
    robots.tick(1)
    assert world.ball()["x_m"] > r + rb + 0.002
    assert [e.kind for e in world.drain_events()] == ["kick"]

    robots, world = _kick_rig(r + rb + 0.2)
    assert not world.kick_zone(0)
    assert world.kick(0, energy_j) == 0.0
    robots.tick(10)
    assert world.ball()["x_m"] == r + rb + 0.2 and world.ball()["vx_mps"] == 0.0


def _push_wall(mu_max: float) -> tuple[Robots, World, float, float, np.ndarray]:
    """A robot with equal wheel loads (it drives straight) pushes the +x wall for 3 s."""
    p = RobotParams().replace(
        **{"robot.normal_forces_n": (55.53, 55.53, 55.53), "friction.mu_max": mu_max}
    )
    wall = MSL.length_m / 2 + MSL.margin_m
    robots = Robots(at(p, wall - 1.0, 3.0))
    world = World(robots, MSL, BallParams(present=False))
    robots.mode[:] = MODE_SPEED
    robots.target_motor_radps = body_to_motor_radps(p, 2.0, 0.0, 0.0)
    deepest = 0.0
    limited = np.zeros(3, dtype=bool)
    for _ in range(300):
        robots.tick(10)
        deepest = max(deepest, robots.x_m[0] + 0.25 - wall)
        limited = robots.current_limited[0].copy()
    return robots, world, wall, deepest, limited


def test_a_robot_pushing_a_wall_stays_out_of_it_and_its_spinning_wheels_push_the_wall() -> None:
    robots, world, wall, deepest, _ = _push_wall(RobotParams().friction.mu_max)
    assert deepest < 0.002  # stated tolerance: 2 mm
    assert robots.x_m[0] + 0.25 == pytest.approx(wall, abs=0.002)
    assert abs(world_velocity(robots, 0)[0]) < 1e-3
    assert np.all(robots.slip_mps[0, :2] * np.sign(robots.motor_radps[0, :2]) > 0.3)  # spin
    # at rest against the wall the wheels' traction along x is what the wall takes
    e = L.drive_directions(RobotParams().wheels.angles_rad)
    traction_x = float(robots.force_n[0] @ e[:, 0])
    assert world.contact_force[0, 0] == pytest.approx(-traction_x, rel=0.02)
    assert traction_x > 10.0
    events = world.drain_events()  # the first impact and the smaller bounces after it
    assert {e.b for e in events} == {"wall +x"}
    speeds = [e.value for e in events]
    assert speeds == sorted(speeds, reverse=True) and speeds[0] > 1.0


def test_on_a_grippy_carpet_a_robot_pushing_a_wall_drives_its_motors_into_the_current_limit() -> (
    None
):
    robots, world, wall, deepest, limited = _push_wall(2.0)
    assert deepest < 0.002
    assert limited[:2].all()
    ilim = RobotParams().controller.current_limit_a
    np.testing.assert_allclose(np.abs(robots.current_a[0, :2]), ilim, rtol=1e-9)


@pytest.mark.parametrize("speed", [12.0, 20.0])
def test_the_fastest_ball_bounces_off_a_post_without_tunnelling(speed: float) -> None:
    f = MSL
    post_y = f.goal_width_m / 2 + f.post_radius_m
    world = _ball_world(BallParams(), x=f.length_m / 2 - 2.0)
    world.place_ball(f.length_m / 2 - 2.0, post_y, vx_mps=speed)
    xs = []
    for _ in range(400):
        world.robots.tick(1)
        xs.append(world.ball()["x_m"])
    assert max(xs) < f.length_m / 2 - 0.11 - 0.0625 + 0.002 + speed * 0.0005
    assert world.ball()["vx_mps"] < 0.0


def test_a_goal_is_one_event_per_crossing_and_a_ball_beside_the_post_is_none() -> None:
    f = MSL
    world = _ball_world(BallParams(), x=f.length_m / 2 - 1.0, vx_mps=4.0)
    world.robots.tick(2000)  # in, against the back of the goal, and rest there
    goals = [e for e in world.drain_events() if e.kind == "goal"]
    assert [(g.value) for g in goals] == [1.0]
    assert abs(world.ball()["x_m"]) > f.length_m / 2

    world.place_ball(-f.length_m / 2 + 1.0, f.goal_width_m + 0.5, vx_mps=-4.0)
    world.robots.tick(2000)
    assert [e for e in world.drain_events() if e.kind == "goal"] == []


def test_reruns_are_bit_identical_and_worlds_on_threads_equal_the_serial_loop() -> None:
    def run(two_worlds_parallel: bool) -> np.ndarray:
        p = RobotParams()
        rows = [at(p, -1.0), at(p, 0.2, 0.1)] * 2
        robots = Robots(rows)
        world = World(robots, MSL, BallParams(start_x_m=2.0), starts=[0, 2, 4])
        robots.mode[:] = MODE_SPEED
        robots.target_motor_radps = body_to_motor_radps(p, 2.0, 0.0, 1.0)
        if not two_worlds_parallel:
            from numba import get_num_threads, set_num_threads

            before = get_num_threads()
            set_num_threads(1)
            try:
                robots.tick(1500)
            finally:
                set_num_threads(before)
        else:
            robots.tick(1500)
        return np.concatenate([robots._S.ravel(), world.ball_state().ravel()])

    a, b = run(True), run(True)
    assert np.array_equal(a, b)
    assert np.array_equal(a, run(False))
    half = a[: 2 * L.NS], a[2 * L.NS : 4 * L.NS]
    assert np.array_equal(*half)  # the two worlds are the same world


def test_overlapping_or_outside_bodies_are_clear_errors() -> None:
    p = RobotParams()
    with pytest.raises(WorldError, match=r"robot0 at \(0, 0\) m overlaps robot1"):
        World(Robots([p, p]), MSL, BallParams(start_x_m=3.0))
    with pytest.raises(WorldError, match="overlaps the ball"):
        World(Robots(p), MSL, BallParams())
    robots = Robots(at(p, -3.0))
    world = World(robots, MSL, BallParams())
    with pytest.raises(WorldError, match="the ball at .* is outside the boundary"):
        world.place_ball(0.0, MSL.width_m / 2 + MSL.margin_m)
    with pytest.raises(WorldError, match="on goal"):
        world.place_robot(0, MSL.length_m / 2 + 0.3, 0.0, 0.0)
    with pytest.raises(WorldError, match="non-finite"):
        world.place_ball(math.nan, 0.0)
    with pytest.raises(WorldError, match="builds no world"):
        World(robots, FieldParams(), BallParams())


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("circle 1 2", "expected 'circle X Y R'"),
        ("square 1 2 3", "expected"),
        ("box 1 2 x 3", "numbers expected"),
        ("circle 1 2 nan", "non-finite"),
        ("circle 100 0 1", "inside the boundary"),
    ],
)
def test_a_malformed_obstacle_list_names_the_key(text: str, match: str) -> None:
    with pytest.raises(ParameterError, match=match) as info:
        FieldParams(preset="msl", obstacles=text).validate()
    assert info.value.key == "field.obstacles"


def test_a_turned_box_obstacle_turns_a_robot_back_without_letting_it_in() -> None:
    field = FieldParams(preset="msl", obstacles="box 1.0 0 0.4 2.0 30; circle -3 3 0.5")
    p = slippery(RobotParams())
    robots = Robots(at(p, -0.5))
    world = World(robots, field, BallParams(present=False))
    robots.vx_mps = [1.0]
    box = world._OB[0, world.obstacle_names[0].index("obstacle 1")]
    normal = np.array([-box[5], -box[6]])  # the face towards -x, turned by 30 deg
    closest = np.inf
    for _ in range(1500):
        robots.tick(1)
        closest = min(closest, _static_distance_py(box, robots.x_m[0], robots.y_m[0]))
    assert closest > 0.25 - 0.002
    v = world_velocity(robots, 0)
    assert v @ normal > 0.0  # moving away from the face
    assert [e.b for e in world.drain_events()] == ["obstacle 1"]
