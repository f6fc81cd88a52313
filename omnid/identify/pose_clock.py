"""Putting a pose log on the CAN log's clock (pure: no I/O).

The rule: a pose's time plus ``offset_s`` is a time of the CAN log's clock. Both logs written on
one machine (candump's kernel timestamps and a ROS 2 bag's or a localisation's UNIX times) need no
offset; a log on another clock (a motion-capture PC's, seconds from its start) needs the offset
that maps it, which the non-overlap error suggests. Poses outside the CAN log's span are dropped
with a warning; the measurement delay (latency) is estimated afterwards from the signals.
"""

from __future__ import annotations

import numpy as np

from omnid.errors import UsageError
from omnid.identify.logs import PoseLog


def on_log_clock(
    pose: PoseLog, start_s: float, end_s: float, offset_s: float = 0.0, name: str = "poses"
) -> PoseLog:
    """``pose`` shifted by ``offset_s`` and cut to the CAN log's span ``start_s .. end_s``."""
    t = pose.t_s + offset_s
    shifted = f" (after --pose-offset {offset_s:+.6g} s)" if offset_s else ""
    if t[-1] < start_s or t[0] > end_s:
        raise UsageError(
            f"{name}: the poses span {t[0]:.6f} .. {t[-1]:.6f} s{shifted}, the CAN log "
            f"{start_s:.6f} .. {end_s:.6f} s: they do not overlap. Pose times must be on the CAN "
            f"log's clock; if the poses' t = {pose.t_s[0]:.6f} is the CAN log's first frame, "
            f"give --pose-offset {start_s - pose.t_s[0]:.6f}"
        )
    keep = (t >= start_s) & (t <= end_s)
    if np.count_nonzero(keep) < 2:
        raise UsageError(f"{name}: fewer than two poses within the CAN log's span{shifted}")
    warnings = list(pose.warnings)
    before, after = int(np.count_nonzero(t < start_s)), int(np.count_nonzero(t > end_s))
    if before or after:
        warnings.append(
            f"{name}: {before} poses before and {after} after the CAN log's span dropped "
            f"(poses {t[0]:.3f} .. {t[-1]:.3f} s, CAN log {start_s:.3f} .. {end_s:.3f} s)"
        )
    return PoseLog(
        t[keep],
        pose.x_m[keep],
        pose.y_m[keep],
        pose.heading_rad[keep],
        source=pose.source,
        warnings=tuple(warnings),
    )
