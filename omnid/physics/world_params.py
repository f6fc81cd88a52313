"""The world's parameter sections: ``field`` (lines, boundary, goals, obstacles) and ``ball``.

``field.preset = "none"`` (the default) is today's empty space: no world is built and every
robot drives alone. ``"msl"`` builds a field whose sizes default to the RoboCup Middle Size
League rulebook's (docs/field.md cites it); every size is a key of its own. Pure module: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from omnid.schema import ParameterError, check_fields, param

FIELD_PRESETS = ("none", "msl")


class Obstacle(NamedTuple):
    """A static obstacle in the field frame: a circle (``length_m = width_m = 0``, ``radius_m``)
    or a box (``length_m`` along ``heading_rad``, ``width_m`` across it)."""

    shape: str
    x_m: float
    y_m: float
    radius_m: float = 0.0
    length_m: float = 0.0
    width_m: float = 0.0
    heading_rad: float = 0.0


def parse_obstacles(text: str) -> tuple[Obstacle, ...]:
    """``"circle X Y R; box X Y LENGTH WIDTH [HEADING_DEG]"`` -> obstacles (metres, degrees).

    Raises ``ValueError`` naming the bad item.
    """
    out: list[Obstacle] = []
    for n, item in enumerate(p.strip() for p in text.split(";")):
        if not item:
            continue
        words = item.split()
        try:
            values = [float(w) for w in words[1:]]
        except ValueError:
            raise ValueError(
                f"obstacle {n + 1} ({item!r}): numbers expected after the shape"
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"obstacle {n + 1} ({item!r}): non-finite number")
        if words[0] == "circle" and len(values) == 3 and values[2] > 0.0:
            out.append(Obstacle("circle", values[0], values[1], radius_m=values[2]))
        elif words[0] == "box" and len(values) in (4, 5) and min(values[2:4]) > 0.0:
            heading = math.radians(values[4]) if len(values) == 5 else 0.0
            out.append(Obstacle("box", values[0], values[1], 0.0, values[2], values[3], heading))
        else:
            raise ValueError(
                f"obstacle {n + 1} ({item!r}): expected 'circle X Y R' (R > 0) or "
                "'box X Y LENGTH WIDTH [HEADING_DEG]' (sizes > 0)"
            )
    return tuple(out)


@dataclass(frozen=True)
class FieldParams:
    """Section ``field``: the playing area, its boundary, the goals and static obstacles.

    Field frame: origin at the centre spot, x along the length (towards the ``+x`` goal),
    y across it. The defaults of the sizes are the MSL rulebook's; any key may be changed.
    """

    preset: str = param(
        "none",
        unit="-",
        choices=FIELD_PRESETS,
        doc="'none': no world (every robot alone in empty space, as before); 'msl': a field "
        "with the sizes below, whose defaults are the RoboCup MSL rulebook's (docs/field.md)",
    )
    length_m: float = param(22.0, unit="m", gt=0.5, le=1000.0, doc="length between goal lines")
    width_m: float = param(14.0, unit="m", gt=0.5, le=1000.0, doc="width between side lines")
    margin_m: float = param(
        1.5, unit="m", ge=0.0, le=100.0, doc="distance of the boundary wall outside the lines"
    )
    boundary_height_m: float = param(
        0.5,
        unit="m",
        gt=0.0,
        le=10.0,
        doc="height of the boundary wall (a ball above it flies out)",
    )
    goal_width_m: float = param(2.4, unit="m", gt=0.0, le=100.0, doc="inner width between posts")
    goal_depth_m: float = param(0.6, unit="m", gt=0.0, le=100.0, doc="depth behind the goal line")
    goal_height_m: float = param(1.0, unit="m", gt=0.0, le=10.0, doc="height of the crossbar")
    post_radius_m: float = param(
        0.0625, unit="m", gt=0.0, le=1.0, doc="radius of the posts and goal walls (obstacles)"
    )
    obstacles: str = param(
        "",
        unit="-",
        doc="static obstacles, ';'-separated: 'circle X Y R' or 'box X Y LENGTH WIDTH "
        "[HEADING_DEG]' in metres, field frame",
    )
    robot_restitution: float = param(
        0.2, unit="-", ge=0.0, le=1.0, doc="restitution of robot-robot and robot-wall impacts"
    )
    robot_friction: float = param(
        0.3, unit="-", ge=0.0, le=5.0, doc="Coulomb friction of robot-robot and robot-wall contact"
    )
    robot_height_m: float = param(
        0.7, unit="m", gt=0.0, le=10.0, doc="robot height: a ball flying higher passes over it"
    )

    @property
    def enabled(self) -> bool:
        """Whether a world is built at all."""
        return self.preset != "none"

    @property
    def obstacle_list(self) -> tuple[Obstacle, ...]:
        """:attr:`obstacles` parsed (validated by :meth:`validate`)."""
        return parse_obstacles(self.obstacles)

    def validate(self) -> None:
        """Field checks; the goal fits the goal line and the margin; obstacles parse."""
        check_fields(self, "field")
        f = self
        if f.goal_width_m + 2.0 * f.post_radius_m >= f.width_m:
            raise ParameterError(
                "field.goal_width_m", f.goal_width_m, f"< field.width_m ({f.width_m:g}) - posts"
            )
        if f.enabled and f.goal_depth_m + f.post_radius_m >= f.margin_m:
            raise ParameterError(
                "field.goal_depth_m",
                f.goal_depth_m,
                f"a goal that fits inside the margin (field.margin_m = {f.margin_m:g})",
            )
        try:
            obstacles = parse_obstacles(self.obstacles)
        except ValueError as exc:
            raise ParameterError("field.obstacles", self.obstacles, str(exc)) from None
        hx, hy = f.length_m / 2 + f.margin_m, f.width_m / 2 + f.margin_m
        for o in obstacles:
            if not (abs(o.x_m) < hx and abs(o.y_m) < hy):
                raise ParameterError(
                    "field.obstacles", self.obstacles, f"obstacles inside the boundary ({o})"
                )


@dataclass(frozen=True)
class BallParams:
    """Section ``ball``: a FIFA size 5 ball on the field carpet (docs/field.md)."""

    mass_kg: float = param(0.43, unit="kg", gt=0.0, le=100.0, doc="mass (FIFA size 5: 410-450 g)")
    radius_m: float = param(
        0.11, unit="m", gt=0.0, le=1.0, doc="radius (FIFA size 5: circumference 68-70 cm)"
    )
    inertia_ratio: float = param(
        2.0 / 3.0,
        unit="-",
        gt=0.0,
        le=1.0,
        doc="I / (m r^2): 2/3 for a thin hollow sphere, 2/5 for a solid one",
    )
    rolling_resistance: float = param(
        0.03,
        unit="-",
        ge=0.0,
        le=1.0,
        doc="rolling resistance coefficient: a rolling ball decelerates at this times g (assumed)",
    )
    sliding_friction: float = param(
        0.4,
        unit="-",
        ge=0.0,
        le=5.0,
        doc="sliding friction coefficient against the floor (assumed)",
    )
    floor_restitution: float = param(
        0.6, unit="-", ge=0.0, lt=1.0, doc="restitution of a bounce on the floor (assumed)"
    )
    robot_restitution: float = param(
        0.5, unit="-", ge=0.0, le=1.0, doc="restitution against a robot's body (assumed)"
    )
    wall_restitution: float = param(
        0.6, unit="-", ge=0.0, le=1.0, doc="restitution against walls, posts and obstacles"
    )
    net_restitution: float = param(
        0.1, unit="-", ge=0.0, le=1.0, doc="restitution against a goal's net (assumed: it gives)"
    )
    gravity_mps2: float = param(9.81, unit="m/s^2", gt=0.0, le=100.0, doc="gravity")
    start_x_m: float = param(0.0, unit="m", doc="the ball's place at start, field x")
    start_y_m: float = param(0.0, unit="m", doc="the ball's place at start, field y")
    present: bool = param(True, unit="-", doc="whether the world has a ball")

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "ball")


@dataclass(frozen=True)
class KickerParams:
    """Section ``kicker``: a solenoid kicker fired from a capacitor (docs/field.md).

    A charger of constant power fills the capacitor up to its maximum voltage; a pulse of
    length t discharges it through the coil (time constant R C) and the ball gets an
    ``efficiency`` share of the energy released.
    """

    capacitance_f: float = param(
        4.7e-3, unit="F", gt=0.0, le=10.0, doc="capacitor bank (assumed: 4,700 uF)"
    )
    max_voltage_v: float = param(
        400.0, unit="V", gt=0.0, le=2000.0, doc="voltage the charger stops at (assumed)"
    )
    charger_power_w: float = param(
        150.0, unit="W", gt=0.0, le=1e5, doc="charger output power (assumed)"
    )
    coil_resistance_ohm: float = param(
        2.0, unit="ohm", gt=0.0, le=1000.0, doc="solenoid coil resistance (assumed)"
    )
    efficiency: float = param(
        0.06,
        unit="-",
        gt=0.0,
        le=1.0,
        doc="share of the released energy that reaches the ball as kinetic energy (assumed)",
    )
    max_pulse_s: float = param(
        0.010, unit="s", gt=0.0, le=1.0, doc="longest pulse the board accepts"
    )
    plate_width_m: float = param(
        0.16, unit="m", gt=0.0, le=2.0, doc="width of the kicker plate at the robot's front"
    )
    reach_m: float = param(
        0.03, unit="m", ge=0.0, le=1.0, doc="gap between plate and ball the plunger still hits"
    )
    direction_deg: float = param(
        0.0, unit="deg", ge=-180.0, le=180.0, doc="kick direction in the robot frame"
    )
    chip_angle_deg: float = param(
        35.0, unit="deg", gt=0.0, lt=90.0, doc="launch angle of a chip kick above the floor"
    )

    def validate(self) -> None:
        """Field checks."""
        check_fields(self, "kicker")
