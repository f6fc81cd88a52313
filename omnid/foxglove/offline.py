"""``omnid simulate``'s ``trace.mcap``: the trace written as the live bridge's channels.

:func:`write_trace_mcap` returns None, writing nothing, when the foxglove extra is missing.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from omnid.telemetry.state_record import POSE_FIELDS, TWIST_FIELDS
from omnid.trace import WHEEL_COLUMNS

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.foxglove.mcap_file import McapRecording
    from omnid.offline.metrics import BodyCommand


def trace_records(data: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    """State records (docs/telemetry.md shape) from trace columns; absent fields are left out.

    >>> cols = {"t_s": np.array([0.0]), "x_m": np.array([1.0]), "slip1_mps": np.array([0.5])}
    >>> rec = trace_records(cols)[0]
    >>> rec["pose"], rec["wheels"][0]
    ({'x_m': 1.0}, {'slip_mps': 0.5})
    """
    return [trace_record(data, k) for k in range(len(data["t_s"]))]


def trace_record(
    data: Mapping[str, np.ndarray], k: int, convert: Callable[[Any], Any] = float
) -> dict[str, Any]:
    """The state record of row ``k`` of the trace columns (each value through ``convert``)."""
    wheels = []
    for i in (1, 2, 3):
        cols = ((name, pattern.format(i=i)) for pattern, name in WHEEL_COLUMNS)
        wheels.append({name: convert(data[c][k]) for name, c in cols if c in data})
    return {
        "t_s": convert(data["t_s"][k]),
        "pose": {n: convert(data[n][k]) for n in POSE_FIELDS if n in data},
        "twist": {n: convert(data[n][k]) for n in TWIST_FIELDS if n in data},
        "wheels": wheels,
    }


def write_trace_mcap(
    data: Mapping[str, np.ndarray], path: Path, config: Config, command: BodyCommand
) -> Path | None:
    """Write ``path`` from a trace; None (nothing written) without the foxglove extra."""
    try:
        from omnid.foxglove.channels import robot_shape
        from omnid.foxglove.mcap_file import McapRecording
    except ImportError:
        return None
    from omnid.foxglove.params import FoxgloveParams
    from omnid.telemetry.params import TelemetryParams

    fg: FoxgloveParams = config.build(FoxgloveParams)
    robot = config.build(TelemetryParams).robot_name
    body = dict(
        zip(TWIST_FIELDS, (command.vx_mps, command.vy_mps, command.omega_radps), strict=True)
    )
    field = (fg.field_min_m, fg.field_max_m)
    shape = robot_shape(config.robot_params())
    with McapRecording(path, robot, shape, field, fg.pose_rate_hz, fg.signals_rate_hz) as rec:
        write_trace_messages(rec, data, body)
    return path


def write_trace_messages(
    rec: McapRecording, data: Mapping[str, np.ndarray], command: dict[str, float]
) -> None:
    """Every message of a trace that ``rec``'s rates let through, encoded in bulk
    (:mod:`omnid.foxglove.trace_encode`; the same messages as ``rec.state`` row by row)."""
    from omnid.foxglove.trace_encode import (
        ROW_COLUMNS,
        due_rows,
        log_times_ns,
        pose_messages,
        signals_messages,
    )

    t_s = np.asarray(data["t_s"], dtype=np.float64)
    pose_rate_hz, signals_rate_hz = rec.rates_hz
    pose_rows, signal_rows = due_rows(t_s, pose_rate_hz), due_rows(t_s, signals_rate_hz)
    when = log_times_ns(t_s)
    channels = rec.channels
    shape = (channels.shape.angles_rad, channels.shape.distance_m, channels.shape.wheel_radius_m)
    for start in range(0, max(len(pose_rows), len(signal_rows)), _BLOCK_ROWS):
        # one block of each kind at a time bounds the encoded bytes held at once
        poses = pose_rows[start : start + _BLOCK_ROWS]
        signals = signal_rows[start : start + _BLOCK_ROWS]
        table = np.stack([np.asarray(data[c], dtype=np.float64)[poses] for c in ROW_COLUMNS], 1)
        pose, tf, scene = pose_messages(when[poses], table, channels.robot, shape, channels.field)
        for k, row in enumerate(poses.tolist()):
            channels.log_pose_encoded(pose[k], tf[k], scene[k], int(when[row]))
        for k, text in enumerate(signals_messages(dict(data), signals, command)):
            channels.log_signals_encoded(text, int(when[signals[k]]))


#: due rows of each kind encoded per block
_BLOCK_ROWS = 4096
