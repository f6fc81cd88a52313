"""Reading logs: ``candump -L`` files (python-can's reader), ``omnid record`` MCAP files, pose CSV
(other pose formats: :mod:`omnid.identify.pose_files`).

Every reader returns plain data on one time axis: seconds of the log's own clock. Clock jumps
(a timestamp going backwards, or a gap far longer than the bus ever pauses) are removed here and
reported as warnings, so that the replay sees one continuous time axis.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from omnid.errors import UsageError
from omnid.protocol import CanFrame

#: a forward gap longer than this (and longer than 1000 median frame spacings) is a clock jump, s
CLOCK_JUMP_S = 1.0
#: the pose CSV header (t in s, x and y in m, heading in rad)
POSE_COLUMNS = ("t", "x", "y", "heading")


@dataclass(frozen=True)
class FrameLog:
    """The frames of one log, ``times_s[i]`` the log's timestamp of ``frames[i]``."""

    path: Path
    times_s: NDArray[np.float64]
    frames: tuple[CanFrame, ...]
    warnings: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame, s."""
        return float(self.times_s[-1] - self.times_s[0]) if len(self.frames) else 0.0


@dataclass(frozen=True)
class PoseLog:
    """Poses of a global localisation: times (s), x, y (m), heading (rad); where they came from
    and what reading them noticed."""

    t_s: NDArray[np.float64]
    x_m: NDArray[np.float64]
    y_m: NDArray[np.float64]
    heading_rad: NDArray[np.float64]
    source: str = ""
    warnings: tuple[str, ...] = ()


def repair_clock(times_s: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[str]]:
    """``times_s`` with every clock jump closed to one median spacing, and a warning per jump."""
    t = np.asarray(times_s, dtype=np.float64).copy()
    if t.size < 2:
        return t, []
    steps = np.diff(t)
    positive = steps[steps > 0]
    median = float(np.median(positive)) if positive.size else 0.0
    limit = max(CLOCK_JUMP_S, 1000.0 * median)
    bad = np.flatnonzero((steps < -1e-6) | (steps > limit))
    warnings = []
    for i in bad:
        warnings.append(
            f"clock jump of {steps[i]:+.6g} s after frame {i + 1} (t = {t[i]:.6f}) removed"
        )
    fixed = np.where((steps < -1e-6) | (steps > limit), median, np.maximum(steps, 0.0))
    out = np.concatenate(([t[0]], t[0] + np.cumsum(fixed)))
    return out, warnings


def read_candump(path: Path) -> FrameLog:
    """A ``candump -L`` log (``(ts) iface id#data``), read by ``can.io.CanutilsLogReader``."""
    import can

    times: list[float] = []
    frames: list[CanFrame] = []
    try:
        with can.io.CanutilsLogReader(path) as reader:
            for msg in reader:
                times.append(float(msg.timestamp))
                frames.append(
                    CanFrame(
                        msg.arbitration_id,
                        bytes(msg.data or b""),
                        msg.is_extended_id,
                        msg.is_remote_frame,
                        msg.is_error_frame,
                        msg.is_fd,
                    )
                )
    except (ValueError, IndexError) as exc:
        raise UsageError(
            f"{path}: not a candump -L log (expected lines like "
            f"'(1700000000.000000) can0 201#0000000001000000'): {exc}"
        ) from None
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None
    return _frame_log(path, times, frames)


def read_mcap(path: Path) -> FrameLog:
    """The raw CAN frames of an ``omnid record --can-frames`` MCAP file (topic ``.../can``)."""
    try:
        from mcap.reader import make_reader
    except ImportError:  # pragma: no cover - the foxglove extra
        raise UsageError(f"{path}: reading MCAP needs the mcap package: pip install mcap") from None
    times: list[float] = []
    frames: list[CanFrame] = []
    try:
        with open(path, "rb") as f:
            for _schema, channel, message in make_reader(f).iter_messages():
                if not channel.topic.endswith("/can"):
                    continue
                m = json.loads(message.data)
                times.append(float(m["t_s"]))
                frames.append(
                    CanFrame(
                        int(m["id"]),
                        bytes.fromhex(m["data"]),
                        bool(m.get("extended", False)),
                        bool(m.get("remote", False)),
                        bool(m.get("error", False)),
                        bool(m.get("fd", False)),
                    )
                )
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - mcap raises its own kinds for a damaged file
        raise UsageError(f"{path}: not a readable MCAP file: {exc}") from None
    if not frames:
        raise UsageError(
            f"{path}: no CAN frames in this MCAP file (record with `omnid record --can-frames`)"
        )
    return _frame_log(path, times, frames)


def _frame_log(path: Path, times: Sequence[float], frames: Sequence[CanFrame]) -> FrameLog:
    if not frames:
        raise UsageError(f"{path}: the log holds no CAN frames")
    fixed, warnings = repair_clock(np.asarray(times, dtype=np.float64))
    return FrameLog(path, fixed, tuple(frames), tuple(f"{path.name}: {w}" for w in warnings))


def read_log(path: Path) -> FrameLog:
    """A CAN log by its suffix: ``.mcap`` is MCAP, anything else ``candump -L``."""
    if path.suffix.lower() == ".mcap":
        return read_mcap(path)
    return read_candump(path)


def read_pose_csv(path: Path) -> PoseLog:
    """Poses from a CSV file with header ``t,x,y,heading`` (s, m, m, rad), in time order."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None
    if not rows or tuple(c.strip() for c in rows[0]) != POSE_COLUMNS:
        raise UsageError(f"{path}: a pose CSV starts with the header {','.join(POSE_COLUMNS)}")
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:] if row], dtype=np.float64)
    except ValueError as exc:
        raise UsageError(f"{path}: {exc}") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != 4:
        raise UsageError(f"{path}: needs at least two rows of four numbers")
    if not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
        raise UsageError(f"{path}: times must be finite and increasing")
    heading = np.unwrap(data[:, 3])
    return PoseLog(data[:, 0], data[:, 1], data[:, 2], heading, source=f"{path.name} (CSV)")


def write_pose_csv(path: Path, pose: PoseLog) -> None:
    """Write ``pose`` in the format :func:`read_pose_csv` reads."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(POSE_COLUMNS)
        for t, *rest in zip(pose.t_s, pose.x_m, pose.y_m, pose.heading_rad, strict=True):
            w.writerow([f"{t:.6f}", *(f"{v:.9g}" for v in rest)])


def wrap_angle(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles folded into (-pi, pi]."""
    return np.asarray(-((-np.asarray(a) + math.pi) % (2 * math.pi) - math.pi))
