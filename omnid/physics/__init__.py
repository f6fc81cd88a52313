"""Batched physics of the three-wheeled omni robot (Rajaie et al.), pure: no I/O, no clock.

Sign conventions
----------------
- Robot frame: x forward, y left, z up; omega > 0 counter-clockwise. Field pose (x, y,
  heading) is the robot frame's origin and x-axis angle in the field frame.
- Wheel i sits at polar angle theta_i and distance r from the centre: e_r,i =
  (cos theta_i, sin theta_i); its drive direction is e_theta,i = k x e_r,i = (-sin, cos).
- A positive motor (and wheel) speed pushes the robot along +e_theta,i.
- Slip velocity (paper eq. 5) v_s,i = R w_wheel,i - (e_theta,i . v + r omega): rim speed minus
  the ground speed of the contact point. v_s > 0 means the wheel spins ahead of the ground
  and the traction F_i = f(v_s,i) N_i along e_theta,i is positive (drives the robot).
- The wheel feels -R F_i; the motor shaft feels -R F_i / G, scaled by 1/efficiency when the
  motor drives the wheel and by efficiency when the ground drives the motor.

Every state array has a leading batch axis; see :class:`Robots` and docs/physics.md.
"""

from omnid.physics.friction import friction_coefficient
from omnid.physics.geometry import (
    body_to_motor_radps,
    drive_directions,
    motor_to_body,
    static_normal_forces_n,
)
from omnid.physics.modes import MODE_BRAKE, MODE_FREE, MODE_SPEED, MODE_TORQUE
from omnid.physics.params import (
    ANTI_WINDUP_MODES,
    FRICTION_MODELS,
    ChassisParams,
    ControllerParams,
    DrivetrainParams,
    EncoderParams,
    FrictionParams,
    MotorParams,
    SimulationParams,
    ThermalParams,
    WheelParams,
)
from omnid.physics.robot_params import PHYSICS_SECTIONS, RobotParams
from omnid.physics.robots import Robots

__all__ = [
    "ANTI_WINDUP_MODES",
    "FRICTION_MODELS",
    "MODE_BRAKE",
    "MODE_FREE",
    "MODE_SPEED",
    "MODE_TORQUE",
    "PHYSICS_SECTIONS",
    "ChassisParams",
    "ControllerParams",
    "DrivetrainParams",
    "EncoderParams",
    "FrictionParams",
    "MotorParams",
    "RobotParams",
    "Robots",
    "SimulationParams",
    "ThermalParams",
    "WheelParams",
    "body_to_motor_radps",
    "drive_directions",
    "friction_coefficient",
    "motor_to_body",
    "static_normal_forces_n",
]
