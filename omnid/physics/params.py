"""Physics parameter sections (``robot``, ``wheels``, ``friction``, ``motor``, ``drivetrain``, ...).

Each dataclass is one config section; field names are the config keys and carry SI units.
Defaults are the paper robot ([Rajaie], section 4) where the paper gives a number and
documented assumptions from the drive hardware of that era elsewhere. Sources are cited by the
short names of the References list in docs/physics.md ([Rajaie], [Tribots 2005],
[maxon RE40], [Williams 2002]). Derived values are properties. Pure module: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from omnid.physics.footprint import parse_polygon
from omnid.schema import ParameterError, check_fields, param

FRICTION_MODELS = ("linear", "atan", "peak")
#: a per-wheel parameter: one value for the three wheels, or one each (wheels 1, 2, 3)
PerWheel = float | tuple[float, float, float]


def per_wheel(value: PerWheel) -> tuple[float, float, float]:
    """The three wheels' values of a per-wheel parameter.

    >>> per_wheel(0.3), per_wheel((0.3, 0.31, 0.29))
    ((0.3, 0.3, 0.3), (0.3, 0.31, 0.29))
    """
    if isinstance(value, (tuple, list)):
        return (float(value[0]), float(value[1]), float(value[2]))
    return (float(value), float(value), float(value))


ANTI_WINDUP_MODES = ("conditional", "none")


@dataclass(frozen=True)
class ChassisParams:
    """Section ``robot``: rigid body and how its weight rests on the three wheels."""

    mass_kg: float = param(17.0, unit="kg", gt=0.0, le=1e4, doc="robot mass ([Rajaie], section 4)")
    inertia_kg_m2: float = param(
        0.227, unit="kg m^2", gt=0.0, le=1e4, doc="yaw moment of inertia ([Rajaie], section 4)"
    )
    normal_forces_n: tuple[float, float, float] = param(
        (60.43, 50.63, 55.53),
        unit="N",
        ge=0.0,
        length=3,
        doc="vertical wheel loads N1, N2, N3 ([Rajaie] eq. 20); ignored when compute_normal_forces",
    )
    compute_normal_forces: bool = param(
        False, unit="-", doc="derive the wheel loads from mass, gravity and cog_offset_m instead"
    )
    gravity_mps2: float = param(
        9.80,
        unit="m/s^2",
        gt=0.0,
        le=100.0,
        doc="gravity; 9.80 makes the paper's loads sum to m g (166.59 N)",
    )
    cog_offset_m: tuple[float, float] = param(
        (0.0, 0.0),
        unit="m",
        length=2,
        doc="centre of gravity (x, y) in the robot frame, for computed loads and load transfer",
    )
    cog_height_m: float = param(
        0.15,
        unit="m",
        ge=0.0,
        le=10.0,
        doc="height of the centre of gravity above the floor (assumed), for load transfer",
    )
    load_transfer: bool = param(
        False, unit="-", doc="shift wheel loads under acceleration (uses cog_height_m)"
    )
    footprint_radius_m: float = param(
        0.25,
        unit="m",
        gt=0.0,
        le=10.0,
        doc="radius of the robot's circular footprint, for contacts in a field (MSL robots fit "
        "a 50 x 50 cm square)",
    )
    footprint_polygon_m: str = param(
        "",
        unit="m",
        doc="the footprint as a convex polygon instead of the circle, ';'-separated 'X Y' "
        "vertices in the robot frame (x forward, y left), 3 to 8, round the centre; e.g. "
        "'0.22 -0.2; 0.22 0.2; -0.2 0.25; -0.25 0; -0.2 -0.25'",
    )
    start_x_m: float = param(0.0, unit="m", ge=-1e4, le=1e4, doc="field x of the robot at start")
    start_y_m: float = param(0.0, unit="m", ge=-1e4, le=1e4, doc="field y of the robot at start")
    start_heading_deg: float = param(
        0.0, unit="deg", ge=-360.0, le=360.0, doc="heading of the robot at start"
    )

    def validate(self) -> None:
        """Field checks; the loads must carry some weight."""
        check_fields(self, "robot")
        try:
            parse_polygon(self.footprint_polygon_m)
        except ValueError as exc:
            raise ParameterError(
                "robot.footprint_polygon_m", self.footprint_polygon_m, str(exc)
            ) from None
        if not self.compute_normal_forces and sum(self.normal_forces_n) <= 0.0:
            raise ParameterError(
                "robot.normal_forces_n", self.normal_forces_n, "three loads >= 0 with a sum > 0"
            )


@dataclass(frozen=True)
class WheelParams:
    """Section ``wheels``: omni-wheel geometry in the robot frame (x forward, y left)."""

    radius_m: float = param(0.04, unit="m", gt=0.0, le=1.0, doc="wheel radius ([Tribots 2005])")
    distance_m: float = param(
        0.185,
        unit="m",
        gt=0.0,
        le=10.0,
        doc="distance of each wheel contact from the robot centre ([Tribots 2005])",
    )
    angles_deg: tuple[float, float, float] = param(
        (60.0, -60.0, 180.0),
        unit="deg",
        ge=-360.0,
        le=360.0,
        length=3,
        doc="polar angle of wheels 1, 2, 3 from the x axis; +-60 deg front pair loads wheels 1 "
        "and 2 when driving along +x, as in the experiment of [Rajaie] (inferred from it)",
    )
    roller_friction: float = param(
        0.0,
        unit="-",
        ge=0.0,
        le=1.0,
        doc="friction coefficient of the rollers across the wheel plane (0 = ideal rollers)",
    )

    @property
    def angles_rad(self) -> tuple[float, float, float]:
        """Wheel angles in radians."""
        a = self.angles_deg
        return (math.radians(a[0]), math.radians(a[1]), math.radians(a[2]))

    def validate(self) -> None:
        """Field checks; the three drive directions must span the body velocity space."""
        check_fields(self, "wheels")
        det = 0.0
        a = self.angles_rad
        # rows (e_theta_x, e_theta_y, 1): determinant / r of the kinematic matrix
        rows = [(-math.sin(t), math.cos(t), 1.0) for t in a]
        det = (
            rows[0][0] * (rows[1][1] * rows[2][2] - rows[1][2] * rows[2][1])
            - rows[0][1] * (rows[1][0] * rows[2][2] - rows[1][2] * rows[2][0])
            + rows[0][2] * (rows[1][0] * rows[2][1] - rows[1][1] * rows[2][0])
        )
        if abs(det) < 0.05:
            raise ParameterError(
                "wheels.angles_deg",
                self.angles_deg,
                "three distinct angles whose drive directions span the plane (e.g. 60, -60, 180)",
            )


@dataclass(frozen=True)
class FrictionParams:
    """Section ``friction``: traction coefficient mu as an odd function of slip velocity."""

    model: str = param(
        "linear",
        unit="-",
        choices=FRICTION_MODELS,
        doc="linear: saturated linear ([Rajaie] Fig. 3); atan: mu_max 2/pi atan(v/v_c) "
        "([Williams 2002]); "
        "peak: rises to mu_max at v_c then slides down towards slide_ratio mu_max",
    )
    mu_max: float = param(0.25, unit="-", gt=0.0, le=5.0, doc="peak friction ([Rajaie], section 4)")
    slip_velocity_mps: float = param(
        0.1,
        unit="m/s",
        gt=0.0,
        le=10.0,
        doc="characteristic slip velocity v_c: end of the linear part / atan scale / peak "
        "location (assumed; [Rajaie] Fig. 3 gives no scale in the text)",
    )
    slide_ratio: float = param(
        0.7,
        unit="-",
        gt=0.0,
        le=1.0,
        doc="peak model only: sliding friction at large slip as a fraction of mu_max (assumed)",
    )

    def validate(self) -> None:
        """Field checks (the model name is one of FRICTION_MODELS)."""
        check_fields(self, "friction")

    @property
    def model_code(self) -> int:
        """Index of the model in FRICTION_MODELS, as used by the kernel."""
        return FRICTION_MODELS.index(self.model)


@dataclass(frozen=True)
class MotorParams:
    """Section ``motor``: DC motor per wheel, [Rajaie] eqs. 13-17 ([maxon RE40], 24 V winding).

    The winding's constants take one value for all three motors or a list of three, since
    motors of one type differ by several percent.
    """

    resistance_ohm: PerWheel = param(
        0.3,
        unit="ohm",
        gt=0.0,
        le=100.0,
        per_wheel=True,
        doc="terminal resistance at reference_temperature_c ([maxon RE40])",
    )
    back_emf_v_s_per_rad: PerWheel = param(
        0.0301,
        unit="V s/rad",
        gt=0.0,
        le=10.0,
        per_wheel=True,
        doc="K_u of eq. 13 (317 rpm/V, [maxon RE40])",
    )
    torque_constant_nm_per_a: PerWheel = param(
        0.0302,
        unit="N m/A",
        gt=0.0,
        le=10.0,
        per_wheel=True,
        doc="torque per ampere, 1/K_i of eq. 17 (30.2 mN m/A, [maxon RE40])",
    )
    rotor_inertia_kg_m2: float = param(
        1.38e-5, unit="kg m^2", gt=0.0, le=1.0, doc="rotor inertia (134-142 g cm^2, [maxon RE40])"
    )
    supply_voltage_v: float = param(24.0, unit="V", gt=0.0, le=1000.0, doc="bridge supply voltage")
    resistance_tempco_per_k: float = param(
        0.0039,
        unit="1/K",
        ge=0.0,
        le=0.01,
        doc="winding resistance rise per kelvin above reference_temperature_c (copper)",
    )
    reference_temperature_c: float = param(
        25.0,
        unit="C",
        ge=-60.0,
        le=200.0,
        doc="winding temperature at which resistance_ohm is given (25 C in maxon data sheets, "
        "[maxon RE40])",
    )

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "motor")


@dataclass(frozen=True)
class DrivetrainParams:
    """Section ``drivetrain``: planetary gearbox and tooth belt between motor and wheel."""

    gearbox_ratio: float = param(
        4.8,
        unit="-",
        gt=0.0,
        le=1000.0,
        doc="planetary gearbox ratio motor:output (4.8:1, [Tribots 2005])",
    )
    belt_ratio: float = param(
        1.0,
        unit="-",
        gt=0.0,
        le=100.0,
        doc="tooth belt ratio gearbox output:wheel (assumed 1: 4.8:1 taken as the total ratio)",
    )
    efficiency: float = param(
        0.9,
        unit="-",
        gt=0.0,
        le=1.0,
        doc="gearbox and belt efficiency, applied in the direction the power flows (assumed)",
    )
    gear_inertia_kg_m2: float = param(
        1.5e-6,
        unit="kg m^2",
        ge=0.0,
        le=1.0,
        doc="gearbox inertia seen at the motor shaft (assumed, planetary ~15 g cm^2)",
    )
    wheel_inertia_kg_m2: float = param(
        2.4e-4,
        unit="kg m^2",
        ge=0.0,
        le=10.0,
        doc="omni wheel inertia about its axle (assumed: 0.3 kg disc of radius 0.04 m)",
    )
    bearing_friction_nm: PerWheel = param(
        0.02,
        unit="N m",
        ge=0.0,
        le=100.0,
        per_wheel=True,
        doc="Coulomb friction at the wheel axle, motor brushes and bearings lumped "
        "(assumed: ~4 mN m no-load torque at the motor times 4.8)",
    )
    viscous_friction_nm_s_per_rad: PerWheel = param(
        1e-4,
        unit="N m s/rad",
        ge=0.0,
        le=100.0,
        per_wheel=True,
        doc="viscous friction at the wheel axle",
    )
    friction_smoothing_radps: float = param(
        0.5,
        unit="rad/s",
        gt=0.0,
        le=100.0,
        doc="wheel speed below which the Coulomb friction ramps linearly through zero",
    )

    @property
    def total_ratio(self) -> float:
        """Motor revolutions per wheel revolution."""
        return self.gearbox_ratio * self.belt_ratio

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "drivetrain")


@dataclass(frozen=True)
class EncoderParams:
    """Section ``encoder``: incremental encoder on the motor shaft."""

    lines_per_rev: int = param(
        500,
        unit="lines",
        ge=1,
        le=1_000_000,
        doc="encoder lines per motor revolution ([Tribots 2005])",
    )
    quadrature: int = param(4, unit="-", ge=1, le=4, doc="edges counted per line (4 = x4)")

    @property
    def counts_per_rev(self) -> int:
        """Counts per motor revolution (2000 by default)."""
        return self.lines_per_rev * self.quadrature

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "encoder")


@dataclass(frozen=True)
class ControllerParams:
    """Section ``controller`` (physics part): the motor-speed PID firmware."""

    kp: float = param(
        0.05, unit="V s/rad", ge=0.0, le=1e3, doc="proportional gain on motor-speed error"
    )
    ki: float = param(1.5, unit="V/rad", ge=0.0, le=1e5, doc="integral gain")
    kd: float = param(
        0.0, unit="V s^2/rad", ge=0.0, le=10.0, doc="derivative gain (on measured speed)"
    )
    rate_hz: float = param(1000.0, unit="Hz", ge=10.0, le=100_000.0, doc="PID update rate")
    current_limit_a: float = param(
        10.0, unit="A", gt=0.0, le=1000.0, doc="bridge current limit (10 A, [Tribots 2005])"
    )
    anti_windup: str = param(
        "conditional",
        unit="-",
        choices=ANTI_WINDUP_MODES,
        doc="conditional: hold the integrator while the output saturates in the error's "
        "direction and bound it to +-supply; none: plain integrator",
    )

    @property
    def period_s(self) -> float:
        """Controller period, s."""
        return 1.0 / self.rate_hz

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "controller")


@dataclass(frozen=True)
class ThermalParams:
    """Section ``thermal``: first-order winding temperature (I^2 R heating)."""

    thermal_resistance_k_per_w: float = param(
        6.4,
        unit="K/W",
        gt=0.0,
        le=1e3,
        doc="winding-to-ambient thermal resistance (assumed, order of [maxon RE40])",
    )
    time_constant_s: float = param(
        40.0,
        unit="s",
        gt=0.0,
        le=1e5,
        doc="thermal time constant of the winding (assumed, order of [maxon RE40])",
    )
    ambient_c: float = param(25.0, unit="C", ge=-60.0, le=200.0, doc="ambient temperature")
    limit_c: float = param(
        155.0,
        unit="C",
        gt=0.0,
        le=400.0,
        doc="maximum winding temperature, for the firmware (155 C, [maxon RE40])",
    )

    @property
    def capacity_j_per_k(self) -> float:
        """Heat capacity of the winding, J/K."""
        return self.time_constant_s / self.thermal_resistance_k_per_w

    def validate(self) -> None:
        """Field checks; the limit lies above ambient."""
        check_fields(self, "thermal")
        if self.limit_c <= self.ambient_c:
            raise ParameterError(
                "thermal.limit_c", self.limit_c, f"> thermal.ambient_c ({self.ambient_c:g})"
            )


@dataclass(frozen=True)
class SimulationParams:
    """Section ``simulation``: integrator substeps and the noise seed."""

    substeps: int = param(
        2,
        unit="-",
        ge=1,
        le=1000,
        doc="integrator substeps per controller period (2 = 0.5 ms at 1 kHz; the slip "
        "coupling is semi-implicit, so the step need not resolve the slip time constant)",
    )
    seed: int = param(0, unit="-", ge=0, le=2**62, doc="seed of the encoder-noise generator")

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "simulation")
