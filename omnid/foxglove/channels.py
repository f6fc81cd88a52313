"""The Foxglove channels of one robot, on one SDK ``Context`` (live server or MCAP file)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import foxglove
from foxglove.channels import (
    FrameTransformChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)

from omnid.foxglove.scene import (
    RobotShape,
    log_message,
    pose_message,
    scene_message,
    transform_message,
)
from omnid.foxglove.signals import can_schema, log_time_ns, signals_message, signals_schema, topics

if TYPE_CHECKING:
    from omnid.physics import RobotParams

Field = tuple[tuple[float, float], tuple[float, float]]


def robot_shape(params: RobotParams) -> RobotShape:
    """The scene's view of the wheel geometry."""
    w = params.wheels
    return RobotShape(w.angles_rad, w.distance_m, w.radius_m)


class RobotChannels:
    """Pose, transform, scene, signals, log and CAN channels of ``robot`` in ``context``.

    Every message is logged with ``log_time`` = its simulation time (ns since t = 0), so the
    ground truth and the bus share one time axis.
    """

    def __init__(self, context: foxglove.Context, robot: str, shape: RobotShape, field: Field):
        t = topics(robot)
        self.robot, self.shape, self.field = robot, shape, field
        self.pose = PoseInFrameChannel(t["pose"], context=context)
        self.tf = FrameTransformChannel(t["tf"], context=context)
        self.scene = SceneUpdateChannel(t["scene"], context=context)
        self.signals = foxglove.Channel(t["signals"], schema=signals_schema(), context=context)
        self.log = LogChannel(t["log"], context=context)
        self.can = foxglove.Channel(t["can"], schema=can_schema(), context=context)
        self.counts: dict[str, int] = dict.fromkeys(("pose", "signals", "log", "can"), 0)

    def log_pose(self, record: dict[str, Any]) -> None:
        """Pose, transform and scene of one state record."""
        when = log_time_ns(record["t_s"])
        self.pose.log(pose_message(record), log_time=when)
        self.tf.log(transform_message(record, self.robot), log_time=when)
        self.scene.log(scene_message(record, self.robot, self.shape, self.field), log_time=when)
        self.counts["pose"] += 1

    def log_signals(self, record: dict[str, Any], command: dict[str, float] | None = None) -> None:
        """The numeric signals of one state record (and the body-velocity command, if known)."""
        message = signals_message(record, command)
        self.signals.log(message, log_time=log_time_ns(record["t_s"]))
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
