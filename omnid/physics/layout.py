"""Column layout of the batched state and parameter arrays shared by the kernel and ``Robots``.

State ``S`` is (N, NS) float64: chassis scalars, then blocks of three per-wheel columns.
Parameters ``P`` are (N, NP) float64, one packed row per robot (:func:`pack_params`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from omnid.physics.footprint import MAX_VERTICES, bounding_radius_m, parse_polygon
from omnid.physics.geometry import (
    drive_directions,
    load_transfer_matrix,
    static_normal_forces_n,
)
from omnid.physics.params import ANTI_WINDUP_MODES, per_wheel
from omnid.physics.robot_params import RobotParams

# --- state: chassis scalars
X, Y, HEADING, VX, VY, OMEGA, FX, FY = range(8)
#: per-wheel blocks, each 3 columns starting at CHASSIS + 3 * block
CHASSIS = 8
WHEEL_BLOCKS = (
    "motor_radps",
    "motor_angle_rad",
    "wheel_radps",
    "measured_motor_radps",
    "current_a",
    "voltage_v",
    "temperature_c",
    "slip_mps",
    "force_n",
    "normal_force_n",
    "integrator_v",
    "encoder_reading",
    "voltage_command_v",
    "target_motor_radps",
    "kp",
    "ki",
    "kd",
    "current_limit_a",
    "encoder_noise_counts",
    "target_current_a",
)
(
    W_MOTOR,
    W_ANGLE,
    W_WHEEL,
    W_MEAS,
    W_CUR,
    W_VOLT,
    W_TEMP,
    W_SLIP,
    W_FORCE,
    W_NORMAL,
    W_INTEG,
    W_READING,
    W_UCMD,
    W_TARGET,
    W_KP,
    W_KI,
    W_KD,
    W_ILIM,
    W_NOISE,
    W_ITGT,
) = (CHASSIS + 3 * k for k in range(len(WHEEL_BLOCKS)))
NS = CHASSIS + 3 * len(WHEEL_BLOCKS)

# --- parameters: (name, width) in row order; a width of 3 is one column per wheel
P_FIELDS = (
    ("mass", 1),
    ("inertia", 1),
    ("etx", 3),
    ("ety", 3),
    ("dist", 1),
    ("n", 3),
    ("lt", 6),
    ("wheel_radius", 1),
    ("ratio", 1),
    ("efficiency", 1),
    ("motor_inertia", 1),
    ("coulomb", 3),
    ("viscous", 3),
    ("smooth", 1),
    ("fmodel", 1),
    ("mu", 1),
    ("vc", 1),
    ("mu_slide", 1),
    ("mu_roll", 1),
    ("resistance", 3),
    ("ku", 3),
    ("kt", 3),
    ("supply", 1),
    ("tempco", 1),
    ("tref", 1),
    ("cpr", 1),
    ("period", 1),
    ("anti_windup", 1),
    ("rth", 1),
    ("cth", 1),
    ("ambient", 1),
    ("substeps", 1),
    ("seed", 1),
    ("footprint", 1),
    ("nvert", 1),
    ("vert", 2 * MAX_VERTICES),
)
#: one name per column: ``name`` for a scalar, ``name0``..``name2`` (``lt0``..``lt5``) for blocks
P_NAMES = tuple(n if w == 1 else f"{n}{k}" for n, w in P_FIELDS for k in range(w))


def _starts() -> list[int]:
    """The first column of each of :data:`P_FIELDS`."""
    out, at = [], 0
    for _name, width in P_FIELDS:
        out.append(at)
        at += width
    return out


(
    P_MASS,
    P_INERTIA,
    P_ETX,
    P_ETY,
    P_DIST,
    P_N,
    P_LT,
    P_RADIUS,
    P_RATIO,
    P_EFF,
    P_JM,
    P_COUL,
    P_VISC,
    P_SMOOTH,
    P_FMODEL,
    P_MU,
    P_VC,
    P_MUSLIDE,
    P_MUROLL,
    P_RES,
    P_KU,
    P_KT,
    P_SUPPLY,
    P_TEMPCO,
    P_TREF,
    P_CPR,
    P_PERIOD,
    P_AW,
    P_RTH,
    P_CTH,
    P_AMBIENT,
    P_SUBSTEPS,
    P_SEED,
    P_FOOTPRINT,
    P_NVERT,
    P_VERT,
) = _starts()
NP = len(P_NAMES)

#: the seed column holds the seed modulo 2**52 so that it is exact in a float64
_SEED_MOD = 2**52


def pack_params(params: RobotParams) -> NDArray[np.float64]:
    """One kernel parameter row (NP,) from validated ``params``."""
    row = np.zeros(NP)
    e = drive_directions(params.wheels.angles_rad)
    g = params.drivetrain.total_ratio
    row[P_MASS] = params.robot.mass_kg
    row[P_INERTIA] = params.robot.inertia_kg_m2
    row[P_ETX : P_ETX + 3] = e[:, 0]
    row[P_ETY : P_ETY + 3] = e[:, 1]
    row[P_DIST] = params.wheels.distance_m
    row[P_N : P_N + 3] = static_normal_forces_n(params)
    row[P_LT : P_LT + 6] = load_transfer_matrix(params).ravel()
    row[P_RADIUS] = params.wheels.radius_m
    row[P_RATIO] = g
    row[P_EFF] = params.drivetrain.efficiency
    row[P_JM] = params.motor_side_inertia_kg_m2
    d = params.drivetrain
    row[P_COUL : P_COUL + 3] = np.array(per_wheel(d.bearing_friction_nm)) / g
    row[P_VISC : P_VISC + 3] = np.array(per_wheel(d.viscous_friction_nm_s_per_rad)) / g**2
    row[P_SMOOTH] = params.drivetrain.friction_smoothing_radps * g
    row[P_FMODEL] = params.friction.model_code
    row[P_MU] = params.friction.mu_max
    row[P_VC] = params.friction.slip_velocity_mps
    row[P_MUSLIDE] = params.friction.slide_ratio * params.friction.mu_max
    row[P_MUROLL] = params.wheels.roller_friction
    row[P_RES : P_RES + 3] = per_wheel(params.motor.resistance_ohm)
    row[P_KU : P_KU + 3] = per_wheel(params.motor.back_emf_v_s_per_rad)
    row[P_KT : P_KT + 3] = per_wheel(params.motor.torque_constant_nm_per_a)
    row[P_SUPPLY] = params.motor.supply_voltage_v
    row[P_TEMPCO] = params.motor.resistance_tempco_per_k
    row[P_TREF] = params.motor.reference_temperature_c
    row[P_CPR] = params.encoder.counts_per_rev
    row[P_PERIOD] = params.controller.period_s
    row[P_AW] = 1.0 if params.controller.anti_windup == ANTI_WINDUP_MODES[0] else 0.0
    row[P_RTH] = params.thermal.thermal_resistance_k_per_w
    row[P_CTH] = params.thermal.capacity_j_per_k
    row[P_AMBIENT] = params.thermal.ambient_c
    row[P_SUBSTEPS] = params.simulation.substeps
    row[P_SEED] = params.simulation.seed % _SEED_MOD
    polygon = parse_polygon(params.robot.footprint_polygon_m)
    if polygon:  # the polygon's farthest vertex bounds it: the contacts' broad phase
        row[P_FOOTPRINT] = bounding_radius_m(polygon)
        row[P_NVERT] = len(polygon)
        row[P_VERT : P_VERT + 2 * len(polygon)] = np.ravel(polygon)
    else:
        row[P_FOOTPRINT] = params.robot.footprint_radius_m
    return row


def initial_state(params: RobotParams) -> NDArray[np.float64]:
    """State row (NS,) of a robot at rest at the origin, controller idle, gains from params."""
    s = np.zeros(NS)
    s[X], s[Y] = params.robot.start_x_m, params.robot.start_y_m
    s[HEADING] = math.radians(params.robot.start_heading_deg)
    s[W_TEMP : W_TEMP + 3] = params.thermal.ambient_c
    s[W_NORMAL : W_NORMAL + 3] = static_normal_forces_n(params)
    set_gains(s, params)
    return s


def set_gains(s: NDArray[np.float64], params: RobotParams) -> None:
    """Write the controller gains and current limit of ``params`` into state row ``s``."""
    c = params.controller
    s[W_KP : W_KP + 3] = c.kp
    s[W_KI : W_KI + 3] = c.ki
    s[W_KD : W_KD + 3] = c.kd
    s[W_ILIM : W_ILIM + 3] = c.current_limit_a


TWO_PI = 2.0 * math.pi
