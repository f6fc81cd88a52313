"""Column layout of the world arrays shared by the world kernel and :class:`World`.

One world per row: ``F`` (NW, NF) its parameters, ``B`` (NW, NB) its ball, ``OB`` (NW, K, 8)
its static obstacles, each ``(kind, a0..a5, part)`` (part: 0 wall or obstacle, 1 goal post,
2 goal net; a ball above the crossbar passes over posts and nets); events ``EV``
(NW, cap, 5) as ``(tick, kind, a, b, value)``. Pure module.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from omnid.physics.world_params import BallParams, FieldParams

# --- world parameters (one row per world)
(
    F_BALL_M,
    F_BALL_R,
    F_BALL_IR,
    F_CRR,
    F_MUS,
    F_EFLOOR,
    F_EBR,
    F_EBW,
    F_G,
    F_ERR,
    F_MUR,
    F_HALF_L,
    F_HALF_W,
    F_GOAL_HW,
    F_GOAL_H,
    F_ROBOT_H,
    F_BALL_ON,
    F_ENET,
    F_POST_R,
) = range(19)
NF = 19

# --- ball state: position of its lowest point's height z (0 on the floor), velocity, the
# spin about the field x and y axes, and the goal it is in (0, +1, -1)
B_X, B_Y, B_Z, B_VX, B_VY, B_VZ, B_WX, B_WY, B_GOAL = range(9)
NB = 9

# --- static obstacle kinds: a half-plane (nx, ny, offset: inside where n . p <= offset),
# a capsule (ax, ay, bx, by, radius; a circle when a = b), a box (cx, cy, half length,
# half width, cos, sin of its heading)
OB_PLANE, OB_CAPSULE, OB_BOX = 0, 1, 2
NOB = 8
#: the part an obstacle is (its last column)
PART_WALL, PART_POST, PART_NET = 0.0, 1.0, 2.0

# --- event kinds
EV_CONTACT, EV_GOAL = 0, 1
NEV = 5
#: body code of the ball in events; static obstacle k is ``-2 - k``
BALL = -1


def pack_world(field: FieldParams, ball: BallParams) -> NDArray[np.float64]:
    """One world parameter row (NF,) from validated sections."""
    row = np.zeros(NF)
    row[F_BALL_M] = ball.mass_kg
    row[F_BALL_R] = ball.radius_m
    row[F_BALL_IR] = ball.inertia_ratio
    row[F_CRR] = ball.rolling_resistance
    row[F_MUS] = ball.sliding_friction
    row[F_EFLOOR] = ball.floor_restitution
    row[F_EBR] = ball.robot_restitution
    row[F_EBW] = ball.wall_restitution
    row[F_G] = ball.gravity_mps2
    row[F_ERR] = field.robot_restitution
    row[F_MUR] = field.robot_friction
    row[F_HALF_L] = field.length_m / 2.0
    row[F_HALF_W] = field.width_m / 2.0
    row[F_GOAL_HW] = field.goal_width_m / 2.0
    row[F_GOAL_H] = field.goal_height_m
    row[F_ROBOT_H] = field.robot_height_m
    row[F_BALL_ON] = 1.0 if ball.present else 0.0
    row[F_ENET] = ball.net_restitution
    row[F_POST_R] = field.post_radius_m
    return row


def static_obstacles(field: FieldParams) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """The field's static obstacles as rows (K, NOB) and a name for each.

    The boundary is four walls ``field.margin_m`` outside the lines; each goal is two posts
    on the goal line and its net: sides from the posts to the back, and the back, each as
    thick as the posts.
    """
    hx = field.length_m / 2.0
    hy = field.width_m / 2.0
    m = field.margin_m
    rows: list[list[float]] = []
    names: list[str] = []
    for nx, ny, off, name in (
        (1.0, 0.0, hx + m, "wall +x"),
        (-1.0, 0.0, hx + m, "wall -x"),
        (0.0, 1.0, hy + m, "wall +y"),
        (0.0, -1.0, hy + m, "wall -y"),
    ):
        rows.append([OB_PLANE, nx, ny, off, 0.0, 0.0, 0.0, 0.0])
        names.append(name)
    pr = field.post_radius_m
    py = field.goal_width_m / 2.0 + pr
    back = hx + field.goal_depth_m
    for side in (1.0, -1.0):
        tag = "+x" if side > 0 else "-x"
        for sy in (1.0, -1.0):
            y = sy * py
            rows.append([OB_CAPSULE, side * hx, y, side * hx, y, pr, 0.0, PART_POST])
            names.append(f"goal {tag} post {'+y' if sy > 0 else '-y'}")
            rows.append([OB_CAPSULE, side * hx, y, side * back, y, pr, 0.0, PART_NET])
            names.append(f"goal {tag} net {'+y' if sy > 0 else '-y'}")
        rows.append([OB_CAPSULE, side * back, -py, side * back, py, pr, 0.0, PART_NET])
        names.append(f"goal {tag} net back")
    for k, o in enumerate(field.obstacle_list):
        if o.shape == "circle":
            rows.append([OB_CAPSULE, o.x_m, o.y_m, o.x_m, o.y_m, o.radius_m, 0.0, 0.0])
        else:
            c, s = math.cos(o.heading_rad), math.sin(o.heading_rad)
            rows.append([OB_BOX, o.x_m, o.y_m, o.length_m / 2, o.width_m / 2, c, s, 0.0])
        names.append(f"obstacle {k + 1}")
    return np.array(rows, dtype=np.float64).reshape(-1, NOB), tuple(names)
