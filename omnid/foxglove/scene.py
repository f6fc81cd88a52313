"""Foxglove messages of a state record: pose, field -> robot transform, the 3D scene, logs.

The robot entity is drawn in the robot's body frame (moved by the transform): a disc for the
body, an arrow for its heading, a box per wheel at its polar angle, and per wheel an arrow for
its traction force and one for its slip velocity, both along the wheel's drive direction.
The field entity is the outline rectangle in the field frame. On a field (docs/field.md) the
world scene draws the field's lines, walls, goals and obstacles and the ball.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    LinePrimitive,
    LinePrimitiveLineType,
    Log,
    LogLevel,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from omnid.foxglove.signals import FIELD_FRAME, body_frame

#: arrow length per newton of traction force, m/N
FORCE_SCALE_M_PER_N = 0.01
#: arrow length per m/s of slip velocity, m/(m/s)
SLIP_SCALE_M_PER_MPS = 0.5
#: RGBA of the body, a wheel, a force arrow, a slip arrow and the field outline
COLOURS_RGBA: tuple[tuple[float, float, float, float], ...] = (
    (0.25, 0.45, 0.85, 0.8),
    (0.15, 0.15, 0.15, 1.0),
    (0.9, 0.3, 0.1, 1.0),
    (0.6, 0.1, 0.8, 1.0),
    (0.2, 0.6, 0.2, 1.0),
)
_BODY, _WHEEL, _FORCE, _SLIP, _FIELD = (Color(r=r, g=g, b=b, a=a) for r, g, b, a in COLOURS_RGBA)


class RobotShape(NamedTuple):
    """What the scene needs of the robot's geometry (``wheels`` section)."""

    angles_rad: tuple[float, float, float]
    distance_m: float
    wheel_radius_m: float


def timestamp(t_s: float) -> Timestamp:
    """A Foxglove timestamp on the simulation time axis."""
    ns = max(0, round(t_s * 1e9))
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def yaw(angle_rad: float) -> Quaternion:
    """The rotation by ``angle_rad`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(angle_rad / 2), w=math.cos(angle_rad / 2))


def _pose(x: float, y: float, z: float, angle_rad: float) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=yaw(angle_rad))


def _num(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0.0


def pose_message(record: dict[str, Any]) -> PoseInFrame:
    """The robot's pose in the field frame."""
    p = record["pose"]
    return PoseInFrame(
        timestamp=timestamp(record["t_s"]),
        frame_id=FIELD_FRAME,
        pose=_pose(_num(p["x_m"]), _num(p["y_m"]), 0.0, _num(p["heading_rad"])),
    )


def transform_message(record: dict[str, Any], robot: str) -> FrameTransform:
    """field -> ``<robot>/base``."""
    p = record["pose"]
    return FrameTransform(
        timestamp=timestamp(record["t_s"]),
        parent_frame_id=FIELD_FRAME,
        child_frame_id=body_frame(robot),
        translation=Vector3(x=_num(p["x_m"]), y=_num(p["y_m"]), z=0.0),
        rotation=yaw(_num(p["heading_rad"])),
    )


def _arrow(x: float, y: float, direction_rad: float, length_m: float, colour: Color) -> Any:
    """An arrow from (x, y) of signed length along ``direction_rad`` (None when ~0)."""
    if abs(length_m) < 1e-4:
        return None
    angle = direction_rad if length_m > 0 else direction_rad + math.pi
    length = abs(length_m)
    head = min(0.06, 0.4 * length)
    return ArrowPrimitive(
        pose=_pose(x, y, 0.06, angle),
        shaft_length=length - head,
        shaft_diameter=0.015,
        head_length=head,
        head_diameter=0.04,
        color=colour,
    )


def robot_entity(record: dict[str, Any], robot: str, shape: RobotShape) -> SceneEntity:
    """The robot: body, heading, wheels, force and slip arrows, in its body frame."""
    stamp = timestamp(record["t_s"])
    r = shape.distance_m
    arrows = [_arrow(0.0, 0.0, 0.0, 0.8 * r, _BODY)]
    cubes = []
    for angle, wheel in zip(shape.angles_rad, record.get("wheels", []), strict=False):
        x, y = r * math.cos(angle), r * math.sin(angle)
        drive = angle + math.pi / 2  # e_theta = k x e_r
        cubes.append(
            CubePrimitive(
                pose=_pose(x, y, shape.wheel_radius_m, drive),
                size=Vector3(x=2 * shape.wheel_radius_m, y=0.03, z=2 * shape.wheel_radius_m),
                color=_WHEEL,
            )
        )
        arrows.append(_arrow(x, y, drive, FORCE_SCALE_M_PER_N * _num(wheel.get("force_n")), _FORCE))
        slip = SLIP_SCALE_M_PER_MPS * _num(wheel.get("slip_mps"))
        arrows.append(_arrow(x, y, drive, slip, _SLIP))
    body = CylinderPrimitive(
        pose=_pose(0.0, 0.0, 0.03, 0.0),
        size=Vector3(x=2 * r, y=2 * r, z=0.06),
        bottom_scale=1.0,
        top_scale=1.0,
        color=_BODY,
    )
    return SceneEntity(
        timestamp=stamp,
        frame_id=body_frame(robot),
        id=f"{robot}/robot",
        frame_locked=True,
        arrows=[a for a in arrows if a is not None],
        cubes=cubes,
        cylinders=[body],
    )


def field_entity(
    t_s: float, lower_m: tuple[float, float], upper_m: tuple[float, float]
) -> SceneEntity:
    """The field outline (a rectangle in the field frame)."""
    (x0, y0), (x1, y1) = lower_m, upper_m
    corners = [Point3(x=x, y=y, z=0.0) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineLoop, thickness=0.03, points=corners, color=_FIELD
    )
    return SceneEntity(timestamp=timestamp(t_s), frame_id=FIELD_FRAME, id="field", lines=[line])


def scene_message(
    record: dict[str, Any],
    robot: str,
    shape: RobotShape,
    field: tuple[tuple[float, float], tuple[float, float]],
) -> SceneUpdate:
    """One scene update: the robot and the field outline."""
    return SceneUpdate(
        entities=[robot_entity(record, robot, shape), field_entity(record["t_s"], *field)]
    )


_LEVELS = {
    "fault": LogLevel.Error,
    "bus_down": LogLevel.Warning,
    "overrun": LogLevel.Warning,
    "flag": LogLevel.Warning,
}


def log_message(event: dict[str, Any], robot: str) -> Log:
    """A firmware or daemon event as a Foxglove log line (faults are errors)."""
    kind = str(event.get("kind", "event"))
    node = event.get("node")
    rest = " ".join(f"{k}={v}" for k, v in event.items() if k not in ("t_s", "kind", "source"))
    return Log(
        timestamp=timestamp(float(event.get("t_s", 0.0))),
        level=_LEVELS.get(kind, LogLevel.Info),
        message=f"{kind}: {rest}" if rest else kind,
        name=f"omnid.{robot}" + (f".node{node}" if node is not None else ""),
    )


#: RGBA of the field lines, the walls, goal posts and nets, obstacles, and the ball
WORLD_COLOURS_RGBA: tuple[tuple[float, float, float, float], ...] = (
    (1.0, 1.0, 1.0, 1.0),
    (0.4, 0.4, 0.4, 1.0),
    (0.95, 0.95, 0.95, 0.9),
    (0.5, 0.3, 0.1, 0.9),
    (1.0, 0.55, 0.0, 1.0),
)
_LINES, _WALL, _GOAL, _OBSTACLE, _BALL = (
    Color(r=r, g=g, b=b, a=a) for r, g, b, a in WORLD_COLOURS_RGBA
)


class WorldShape(NamedTuple):
    """What the world scene needs of the field: sizes and the static obstacle rows
    (:func:`omnid.physics.world_layout.static_obstacles`, ``(kind, a0..a5, part)``)."""

    half_length_m: float
    half_width_m: float
    margin_m: float
    goal_height_m: float
    obstacles: tuple[tuple[float, ...], ...]


def _segment(x0: float, y0: float, x1: float, y1: float, colour: Color, z: float = 0.0) -> Any:
    return LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        thickness=0.05,
        points=[Point3(x=x0, y=y0, z=z), Point3(x=x1, y=y1, z=z)],
        color=colour,
    )


def field_world_entity(t_s: float, shape: WorldShape) -> SceneEntity:
    """The field in the field frame: lines, boundary walls, goals and obstacles."""
    hx, hy, m = shape.half_length_m, shape.half_width_m, shape.margin_m
    lines = [
        LinePrimitive(
            type=LinePrimitiveLineType.LineLoop,
            thickness=0.05,
            points=[
                Point3(x=x, y=y, z=0.0) for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
            ],
            color=_LINES,
        ),
        _segment(0.0, -hy, 0.0, hy, _LINES),
    ]
    cubes, cylinders = [], []
    for row in shape.obstacles:
        kind, part = int(row[0]), row[7]
        if kind == 0:  # a wall: the half-plane n . p <= offset, drawn as a low box on its line
            nx, ny, off = row[1], row[2], row[3]
            along = 2 * (hy + m) if nx != 0.0 else 2 * (hx + m)
            cubes.append(
                CubePrimitive(
                    pose=_pose(nx * (off + 0.05), ny * (off + 0.05), 0.25, math.atan2(nx, -ny)),
                    size=Vector3(x=along, y=0.1, z=0.5),
                    color=_WALL,
                )
            )
            continue
        if kind == 1:  # a capsule: a post (a = b), a net segment or a circle obstacle
            ax, ay, bx, by, radius = row[1], row[2], row[3], row[4], row[5]
            colour = _GOAL if part > 0 else _OBSTACLE
            height = shape.goal_height_m if part > 0 else 0.5
            length = math.hypot(bx - ax, by - ay)
            if length == 0.0:
                cylinders.append(
                    CylinderPrimitive(
                        pose=_pose(ax, ay, height / 2, 0.0),
                        size=Vector3(x=2 * radius, y=2 * radius, z=height),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=colour,
                    )
                )
            else:
                cubes.append(
                    CubePrimitive(
                        pose=_pose(
                            (ax + bx) / 2, (ay + by) / 2, height / 2, math.atan2(by - ay, bx - ax)
                        ),
                        size=Vector3(x=length, y=2 * radius, z=height),
                        color=colour,
                    )
                )
            continue
        cx, cy, half_l, half_w, c, s = row[1], row[2], row[3], row[4], row[5], row[6]
        cubes.append(
            CubePrimitive(
                pose=_pose(cx, cy, 0.25, math.atan2(s, c)),
                size=Vector3(x=2 * half_l, y=2 * half_w, z=0.5),
                color=_OBSTACLE,
            )
        )
    return SceneEntity(
        timestamp=timestamp(t_s),
        frame_id=FIELD_FRAME,
        id="world/field",
        lines=lines,
        cubes=cubes,
        cylinders=cylinders,
    )


def ball_entity(t_s: float, ball: dict[str, Any], radius_m: float) -> SceneEntity:
    """The ball: a sphere at its centre, in the field frame."""
    sphere = SpherePrimitive(
        pose=_pose(_num(ball["x_m"]), _num(ball["y_m"]), _num(ball["z_m"]), 0.0),
        size=Vector3(x=2 * radius_m, y=2 * radius_m, z=2 * radius_m),
        color=_BALL,
    )
    return SceneEntity(
        timestamp=timestamp(t_s), frame_id=FIELD_FRAME, id="world/ball", spheres=[sphere]
    )


_SEEN = Color(r=1.0, g=0.55, b=0.0, a=0.35)
_SEEN_ROBOT = Color(r=0.25, g=0.45, b=0.85, a=0.25)


def vision_entity(
    t_s: float, robot: str, frame: dict[str, Any], ball_radius_m: float, footprint_m: float
) -> SceneEntity:
    """What ``robot``'s vision reported last, drawn in its body frame: a translucent ball and
    a translucent disc per robot seen (where the robot believes they are)."""
    spheres, cylinders = [], []
    ball = frame.get("ball")
    if isinstance(ball, dict):
        spheres.append(
            SpherePrimitive(
                pose=_pose(_num(ball.get("x_m")), _num(ball.get("y_m")), _num(ball.get("z_m")), 0),
                size=Vector3(x=2 * ball_radius_m, y=2 * ball_radius_m, z=2 * ball_radius_m),
                color=_SEEN,
            )
        )
    for seen in frame.get("robots", []):
        cylinders.append(
            CylinderPrimitive(
                pose=_pose(_num(seen.get("x_m")), _num(seen.get("y_m")), 0.05, 0.0),
                size=Vector3(x=2 * footprint_m, y=2 * footprint_m, z=0.1),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_SEEN_ROBOT,
            )
        )
    return SceneEntity(
        timestamp=timestamp(t_s),
        frame_id=body_frame(robot),
        id=f"{robot}/vision",
        frame_locked=True,
        spheres=spheres,
        cylinders=cylinders,
    )


def world_scene_message(
    t_s: float,
    shape: WorldShape,
    ball: dict[str, Any] | None,
    ball_radius_m: float,
    visions: Sequence[tuple[str, dict[str, Any] | None, float]] = (),
) -> SceneUpdate:
    """One scene update of the world: the field, the ball (when there is one), and each
    robot's last vision frame (``visions``: robot name, frame or None, its footprint)."""
    entities = [field_world_entity(t_s, shape)]
    if ball is not None:
        entities.append(ball_entity(t_s, ball, ball_radius_m))
    for robot, frame, footprint in visions:
        if frame is not None:
            entities.append(vision_entity(t_s, robot, frame, ball_radius_m, footprint))
    return SceneUpdate(entities=entities)
