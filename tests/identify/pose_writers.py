"""Pose logs written by other people's libraries: ROS 2 bags by rosbags' writer, MCAP files by
the mcap package's writer (Foxglove JSON), shared by the pose tests."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from omnid.identify.logs import PoseLog

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T = TYPESTORE.types
#: the ROS 2 message types of a pose, as written by :func:`ros_message`
ROS_TYPES = (
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/TransformStamped",
    "tf2_msgs/msg/TFMessage",
)


def quaternion(heading: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``heading`` about z."""
    return 0.0, 0.0, math.sin(heading / 2), math.cos(heading / 2)


def _time(t_s: float) -> object:
    ns = round(t_s * 1e9)
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t_s: float, frame: str) -> object:
    return T["std_msgs/msg/Header"](stamp=_time(t_s), frame_id=frame)


def _pose(x: float, y: float, q: Sequence[float]) -> object:
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.1),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
    )


def _transform(t_s: float, child: str, x: float, y: float, q: Sequence[float]) -> object:
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(t_s, "map"),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def ros_message(
    msgtype: str, t_s: float, x: float, y: float, q: Sequence[float], child: str = "base_link"
) -> object:
    """One ROS 2 message of ``msgtype`` holding the pose (x, y, q) stamped ``t_s``."""
    cov = np.zeros(36, dtype=np.float64)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return T[msgtype](header=_header(t_s, "map"), pose=_pose(x, y, q))
    if msgtype == "geometry_msgs/msg/PoseWithCovarianceStamped":
        pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, q), covariance=cov)
        return T[msgtype](header=_header(t_s, "map"), pose=pwc)
    if msgtype == "nav_msgs/msg/Odometry":
        zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=cov
        )
        pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, q), covariance=cov)
        return T[msgtype](header=_header(t_s, "odom"), child_frame_id=child, pose=pwc, twist=twist)
    if msgtype == "geometry_msgs/msg/TransformStamped":
        return _transform(t_s, child, x, y, q)
    if msgtype == "tf2_msgs/msg/TFMessage":  # the robot's frame and a marker's beside it
        other = _transform(t_s, "marker", x + 5.0, y - 5.0, quaternion(1.0))
        return T[msgtype](transforms=[other, _transform(t_s, child, x, y, q)])
    raise ValueError(msgtype)


def write_bag(
    path: Path,
    topics: dict[str, str],
    rows: Sequence[tuple[float, float, float, float]],
    storage: StoragePlugin = StoragePlugin.SQLITE3,
    receive_delay_s: float = 0.0,
) -> Path:
    """A ROS 2 bag at ``path`` with each topic (name -> type) holding ``rows`` (t, x, y,
    heading), received ``receive_delay_s`` after their stamps."""
    with Writer(path, version=9, storage_plugin=storage) as writer:
        for topic, msgtype in topics.items():
            conn = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            for t, x, y, h in rows:
                msg = ros_message(msgtype, t, x, y, quaternion(h))
                data = TYPESTORE.serialize_cdr(msg, msgtype)
                writer.write(conn, round((t + receive_delay_s) * 1e9), data)
    return path


def write_pose_bag(path: Path, pose: PoseLog, storage: StoragePlugin) -> Path:
    """``pose`` as geometry_msgs/msg/PoseStamped on /mocap/pose (beside a /tf of the same)."""
    rows = list(zip(pose.t_s, pose.x_m, pose.y_m, pose.heading_rad, strict=True))
    topics = {"/mocap/pose": "geometry_msgs/msg/PoseStamped"}
    return write_bag(path, topics, rows, storage)


def _json_pose(t_s: float, x: float, y: float, heading: float) -> dict[str, object]:
    ns = round(t_s * 1e9)
    qx, qy, qz, qw = quaternion(heading)
    return {
        "timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000},
        "frame_id": "field",
        "pose": {
            "position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


def write_foxglove_json_mcap(
    path: Path,
    rows: Sequence[tuple[float, float, float, float]],
    topics: Sequence[str] = ("/localisation/pose",),
    several: bool = False,
) -> Path:
    """An MCAP file (the mcap package's writer) with ``foxglove.PoseInFrame`` JSON topics (or
    ``foxglove.PosesInFrame`` of two poses, the robot first, when ``several``), and a JSON topic
    of another type beside them."""
    from mcap.writer import Writer as McapWriter

    with open(path, "wb") as f:
        writer = McapWriter(f)
        writer.start(profile="", library="omnid tests")
        name = "foxglove.PosesInFrame" if several else "foxglove.PoseInFrame"
        schema = writer.register_schema(name, "jsonschema", json.dumps({"title": name}).encode())
        other = writer.register_schema("example.Battery", "jsonschema", b"{}")
        battery = writer.register_channel("/battery", "json", other)
        channels = [writer.register_channel(t, "json", schema) for t in topics]
        for t, x, y, h in rows:
            body = _json_pose(t, x, y, h)
            if several:
                marker = _json_pose(t, 9.0, 9.0, 0.0)["pose"]
                body = {k: v for k, v in body.items() if k != "pose"} | {
                    "poses": [body["pose"], marker]
                }
            ns = round(t * 1e9)
            for ch in channels:
                writer.add_message(ch, ns, json.dumps(body).encode(), ns)
            writer.add_message(battery, ns, b'{"volts": 24.1}', ns)
        writer.finish()
    return path
