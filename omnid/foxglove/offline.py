"""``omnid simulate``'s ``trace.mcap``: the trace written as the live bridge's channels.

:func:`write_trace_mcap` returns None, writing nothing, when the foxglove extra is missing.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from omnid.telemetry.state_record import POSE_FIELDS, TWIST_FIELDS
from omnid.trace import WHEEL_COLUMNS

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.offline.metrics import BodyCommand


def trace_records(data: Mapping[str, np.ndarray]) -> list[dict[str, Any]]:
    """State records (docs/telemetry.md shape) from trace columns; absent fields are left out.

    >>> cols = {"t_s": np.array([0.0]), "x_m": np.array([1.0]), "slip1_mps": np.array([0.5])}
    >>> rec = trace_records(cols)[0]
    >>> rec["pose"], rec["wheels"][0]
    ({'x_m': 1.0}, {'slip_mps': 0.5})
    """
    return [trace_record(data, k) for k in range(len(data["t_s"]))]


def trace_record(data: Mapping[str, np.ndarray], k: int) -> dict[str, Any]:
    """The state record of row ``k`` of the trace columns."""
    wheels = []
    for i in (1, 2, 3):
        cols = ((name, pattern.format(i=i)) for pattern, name in WHEEL_COLUMNS)
        wheels.append({name: float(data[c][k]) for name, c in cols if c in data})
    return {
        "t_s": float(data["t_s"][k]),
        "pose": {n: float(data[n][k]) for n in POSE_FIELDS if n in data},
        "twist": {n: float(data[n][k]) for n in TWIST_FIELDS if n in data},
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
        for k, t_s in enumerate(data["t_s"].tolist()):
            rec.state_at(t_s, functools.partial(trace_record, data, k), body)
    return path
