"""The Foxglove channels of one robot, on one SDK ``Context`` (live server or MCAP file)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import foxglove
from foxglove.channels import LogChannel
from foxglove.messages import FrameTransform, PoseInFrame, SceneUpdate

from omnid.foxglove.scene import (
    RobotShape,
    WorldShape,
    log_message,
    pose_message,
    scene_message,
    transform_message,
    world_scene_message,
)
from omnid.foxglove.signals import can_schema, log_time_ns, signals_message, signals_schema, topics

if TYPE_CHECKING:
    from omnid.physics import RobotParams

Field = tuple[tuple[float, float], tuple[float, float]]


def robot_shape(params: RobotParams) -> RobotShape:
    """The scene's view of the wheel geometry."""
    w = params.wheels
    return RobotShape(w.angles_rad, w.distance_m, w.radius_m)


def _protobuf_channel(topic: str, message: Any, context: foxglove.Context) -> foxglove.Channel:
    """A channel of the SDK's protobuf schema of ``message`` (e.g. ``PoseInFrame``) that takes
    encoded messages: those of ``scene.py`` or :mod:`omnid.foxglove.trace_encode`'s bulk ones."""
    return foxglove.Channel(
        topic, schema=message.get_schema(), message_encoding="protobuf", context=context
    )


class RobotChannels:
    """Pose, transform, scene, signals, log and CAN channels of ``robot`` in ``context``.

    Every message is logged with ``log_time`` = its simulation time (ns since t = 0), so the
    ground truth and the bus share one time axis. The pose, transform and scene channels take
    encoded protobuf (``bytes``), so a message built one by one and one encoded in bulk go the
    same way.
    """

    def __init__(self, context: foxglove.Context, robot: str, shape: RobotShape, field: Field):
        t = topics(robot)
        self.robot, self.shape, self.field = robot, shape, field
        self.pose = _protobuf_channel(t["pose"], PoseInFrame, context)
        self.tf = _protobuf_channel(t["tf"], FrameTransform, context)
        self.scene = _protobuf_channel(t["scene"], SceneUpdate, context)
        self.signals = foxglove.Channel(t["signals"], schema=signals_schema(), context=context)
        self.log = LogChannel(t["log"], context=context)
        self.can = foxglove.Channel(t["can"], schema=can_schema(), context=context)
        self.counts: dict[str, int] = dict.fromkeys(("pose", "signals", "log", "can"), 0)

    def log_pose(self, record: dict[str, Any]) -> None:
        """Pose, transform and scene of one state record."""
        when = log_time_ns(record["t_s"])
        scene = scene_message(record, self.robot, self.shape, self.field)
        self.log_pose_encoded(
            pose_message(record).encode(),
            transform_message(record, self.robot).encode(),
            scene.encode(),
            when,
        )

    def log_pose_encoded(self, pose: bytes, tf: bytes, scene: bytes, when_ns: int) -> None:
        """Pose, transform and scene of one instant, encoded already."""
        self.pose.log(pose, log_time=when_ns)
        self.tf.log(tf, log_time=when_ns)
        self.scene.log(scene, log_time=when_ns)
        self.counts["pose"] += 1

    def log_signals(self, record: dict[str, Any], command: dict[str, float] | None = None) -> None:
        """The numeric signals of one state record (and the body-velocity command, if known)."""
        message = signals_message(record, command)
        self.log_signals_encoded(message, log_time_ns(record["t_s"]))

    def log_signals_encoded(self, message: dict[str, Any] | bytes, when_ns: int) -> None:
        """One signal message: a dict, or its JSON text encoded already."""
        self.signals.log(message, log_time=when_ns)
        self.counts["signals"] += 1

    def log_event(self, event: dict[str, Any]) -> None:
        """A firmware or daemon event as a Log message."""
        self.log.log(log_message(event, self.robot), log_time=log_time_ns(event.get("t_s", 0.0)))
        self.counts["log"] += 1

    def log_frame(self, message: dict[str, Any]) -> None:
        """A raw CAN frame message (:func:`omnid.foxglove.can_frames.frame_message`)."""
        self.can.log(message, log_time=log_time_ns(message["t_s"]))
        self.counts["can"] += 1

    def close(self) -> None:
        """Unadvertise every channel."""
        for channel in (self.pose, self.tf, self.scene, self.signals, self.log, self.can):
            channel.close()


#: the world scene's topic (one for the daemon: its robots share one field)
WORLD_TOPIC = "/omnid/world/scene"


class WorldChannel:
    """The world scene (field, goals, obstacles, ball) in ``context``, on :data:`WORLD_TOPIC`."""

    def __init__(self, context: foxglove.Context, shape: WorldShape, ball_radius_m: float):
        self.shape, self.ball_radius_m = shape, ball_radius_m
        self.scene = _protobuf_channel(WORLD_TOPIC, SceneUpdate, context)
        self.count = 0

    def log(
        self,
        t_s: float,
        ball: dict[str, Any] | None,
        visions: Sequence[tuple[str, dict[str, Any] | None, float]] = (),
    ) -> None:
        """The world at ``t_s`` with the ball (a ``World.ball`` dict, or None) and the robots'
        last vision frames (name, frame or None, footprint radius)."""
        message = world_scene_message(t_s, self.shape, ball, self.ball_radius_m, visions)
        self.scene.log(message.encode(), log_time=log_time_ns(t_s))
        self.count += 1

    def close(self) -> None:
        self.scene.close()


def world_shape(world: Any) -> WorldShape:
    """The scene's view of a :class:`omnid.physics.world.World`'s first field."""
    f = world.fields[0]
    rows = world._OB[0, : int(world._NOBS[0])]
    return WorldShape(
        f.length_m / 2,
        f.width_m / 2,
        f.margin_m,
        f.goal_height_m,
        tuple(tuple(float(v) for v in row) for row in rows),
    )
