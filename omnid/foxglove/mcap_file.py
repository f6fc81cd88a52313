"""MCAP recordings with the live bridge's channels; reading one back, and recovering a cut one.

The file is written by the Foxglove SDK (chunked, zstd) and flushed about every second, so a
recorder killed without warning (SIGKILL, power loss) leaves complete chunks up to the last
flush but no summary; :func:`recover` rewrites such a file into a complete one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import foxglove
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from omnid.errors import OperationError
from omnid.foxglove.channels import Field, RobotChannels, WorldChannel
from omnid.foxglove.scene import RobotShape, WorldShape
from omnid.foxglove.signals import Decimator

FLUSH_INTERVAL_S = 1.0


class McapDamaged(OperationError, ValueError):
    """An MCAP file without its summary (its writer was killed); the message names the fix."""


def recover_hint(path: Path) -> str:
    """How to make a cut recording readable again."""
    return (
        f"{path}: the MCAP file is incomplete (its recorder was killed before it could close "
        f"it)\n  fix: omnid record --recover {path} (writes {recovered_path(path)}), or "
        f"`mcap recover {path} -o fixed.mcap` with the mcap CLI"
    )


def recovered_path(path: Path) -> Path:
    """``run.mcap`` -> ``run.recovered.mcap``."""
    return path.with_name(path.stem + ".recovered" + path.suffix)


class McapRecording:
    """One robot's channels written to an MCAP file, decimated like the live bridge.

    ``state`` takes every state record and keeps those due at ``pose_rate_hz`` (pose,
    transform, scene) and ``signals_rate_hz`` (signals), on the records' simulation time.
    """

    def __init__(
        self,
        path: Path,
        robot: str,
        shape: RobotShape,
        field: Field,
        pose_rate_hz: float = 50.0,
        signals_rate_hz: float = 100.0,
        world: tuple[WorldShape, float] | None = None,
    ) -> None:
        self.path = path
        self.context = foxglove.Context()
        self.writer = foxglove.open_mcap(path, allow_overwrite=True, context=self.context)
        self.channels = RobotChannels(self.context, robot, shape, field)
        #: the world scene (field, ball) on a field: ``world`` is its shape and ball radius
        self.world = None if world is None else WorldChannel(self.context, *world)
        self._world_pose: Decimator | None = None
        self._pose: Decimator | None = None
        self._signals: Decimator | None = None
        self.rates_hz = (pose_rate_hz, signals_rate_hz)  #: (pose, signals)
        self._next_flush = time.monotonic() + FLUSH_INTERVAL_S

    def state(self, record: dict[str, Any], command: dict[str, float] | None = None) -> None:
        """Log what is due of one state record."""
        self.state_at(float(record["t_s"]), lambda: record, command)

    def state_at(
        self,
        t_s: float,
        build: Callable[[], dict[str, Any]],
        command: dict[str, float] | None = None,
    ) -> None:
        """:meth:`state` of the record ``build()`` returns, built only when a channel is due
        at ``t_s`` (a 1 kHz trace at the default rates builds one row in ten)."""
        if self._pose is None or self._signals is None:
            self._pose, self._signals = (
                Decimator(self.rates_hz[0], t_s),
                Decimator(self.rates_hz[1], t_s),
            )
        pose_due, signals_due = self._pose.due(t_s), self._signals.due(t_s)
        if pose_due or signals_due:
            record = build()
            if pose_due:
                self.channels.log_pose(record)
            if signals_due:
                self.channels.log_signals(record, command)
        self._maybe_flush()

    def world_record(self, record: dict[str, Any]) -> None:
        """Log a world record (``omnid/<robot>/world``) as the world scene, at the pose rate."""
        if self.world is None:
            return
        if self._world_pose is None:
            self._world_pose = Decimator(self.rates_hz[0])
        t_s = float(record["t_s"])
        if self._world_pose.due(t_s):
            self.world.log(t_s, record.get("ball"))
            self._maybe_flush()

    def event(self, record: dict[str, Any]) -> None:
        """Log one event record as a Log message."""
        self.channels.log_event(record)
        self._maybe_flush()

    def frame(self, message: dict[str, Any]) -> None:
        """Log one raw CAN frame message."""
        self.channels.log_frame(message)
        self._maybe_flush()

    def _maybe_flush(self) -> None:
        now = time.monotonic()
        if now >= self._next_flush:
            self._next_flush = now + FLUSH_INTERVAL_S
            self.writer.flush()

    def close(self) -> None:
        """Finish the file (summary, footer)."""
        self.writer.close()

    def __enter__(self) -> McapRecording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_summary(path: Path) -> dict[str, int]:
    """Messages per topic of a complete MCAP file; :class:`McapDamaged` for a cut one."""
    try:
        with open(path, "rb") as f:
            counts: dict[str, int] = {}
            for _schema, channel, _message in make_reader(f).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
            return counts
    except (McapError, EOFError, ValueError) as exc:
        raise McapDamaged(recover_hint(path)) from exc


def recover(src: Path, dst: Path) -> int:
    """Copy every complete message of a cut MCAP file into a complete one; the count copied."""
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        return _copy_records(f_in, f_out)


def _copy_records(f_in: IO[bytes], f_out: IO[bytes]) -> int:
    writer = Writer(f_out)
    writer.start(profile="", library="omnid recover")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    copied = 0
    try:
        for record in StreamReader(f_in, skip_magic=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
            elif isinstance(record, Channel):
                channels[record.id] = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schemas.get(record.schema_id, 0),
                    dict(record.metadata),
                )
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(
                    channels[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                copied += 1
    except (McapError, EOFError, ValueError):
        pass  # the cut: everything before it is kept
    writer.finish()
    return copied
