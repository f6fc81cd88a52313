"""Wheel geometry, kinematics and static wheel loads (pure numpy)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from omnid.physics.robot_params import RobotParams


def drive_directions(angles_rad: ArrayLike) -> NDArray[np.float64]:
    """Unit drive directions e_theta,i = k x e_r,i = (-sin theta_i, cos theta_i), shape (3, 2)."""
    a = np.asarray(angles_rad, dtype=np.float64)
    return np.stack([-np.sin(a), np.cos(a)], axis=-1)


def kinematic_matrix(params: RobotParams) -> NDArray[np.float64]:
    """Rows (e_theta_x, e_theta_y, r): ground speed of contact i along e_theta,i = row . (v, w)."""
    e = drive_directions(params.wheels.angles_rad)
    r = np.full((3, 1), params.wheels.distance_m)
    return np.hstack([e, r])


def body_to_motor_radps(
    params: RobotParams, vx_mps: ArrayLike, vy_mps: ArrayLike, omega_radps: ArrayLike
) -> NDArray[np.float64]:
    """Inverse kinematics: motor speeds (..., 3) that roll without slip at body velocity (v, w).

    motor_i = G / R * (e_theta,i . v + r omega), G the total gear ratio, R the wheel radius.
    """
    body = np.stack(
        np.broadcast_arrays(
            np.asarray(vx_mps, dtype=np.float64),
            np.asarray(vy_mps, dtype=np.float64),
            np.asarray(omega_radps, dtype=np.float64),
        ),
        axis=-1,
    )
    scale = params.drivetrain.total_ratio / params.wheels.radius_m
    return np.asarray(scale * body @ kinematic_matrix(params).T, dtype=np.float64)


def motor_to_body(params: RobotParams, motor_radps: ArrayLike) -> NDArray[np.float64]:
    """Forward kinematics (no slip): body velocity (vx, vy, omega) from motor speeds (..., 3)."""
    wheel_mps = np.asarray(motor_radps, dtype=np.float64) * (
        params.wheels.radius_m / params.drivetrain.total_ratio
    )
    return np.asarray(wheel_mps @ np.linalg.inv(kinematic_matrix(params)).T, dtype=np.float64)


def _support_matrix(params: RobotParams) -> NDArray[np.float64]:
    """Rows (1, x_i, y_i) transposed: force and moment balance of the three vertical loads."""
    a = np.asarray(params.wheels.angles_rad)
    r = params.wheels.distance_m
    return np.vstack([np.ones(3), r * np.cos(a), r * np.sin(a)])


def static_normal_forces_n(params: RobotParams) -> NDArray[np.float64]:
    """Wheel loads at rest: the given constants, or solved from m g and the CoG offset.

    Solves sum N_i = m g and sum N_i p_i = m g c (c the horizontal CoG position).
    """
    body = params.robot
    if not body.compute_normal_forces:
        return np.asarray(body.normal_forces_n, dtype=np.float64)
    weight = body.mass_kg * body.gravity_mps2
    rhs = np.array([weight, weight * body.cog_offset_m[0], weight * body.cog_offset_m[1]])
    return np.asarray(np.linalg.solve(_support_matrix(params), rhs), dtype=np.float64)


def load_transfer_matrix(params: RobotParams) -> NDArray[np.float64]:
    """(3, 2) matrix L with N = N_static + L (Fx, Fy), Fx, Fy the net horizontal ground force.

    Moment balance about the CoG at height h: sum N_i (p_i - c) = -h (Fx, Fy); zero when
    load transfer is off.
    """
    if not params.robot.load_transfer:
        return np.zeros((3, 2))
    h = params.robot.cog_height_m
    inv = np.linalg.inv(_support_matrix(params))
    return np.asarray(-h * inv[:, 1:3], dtype=np.float64)
