"""A frame log decoded with the configured protocol: the host's inputs and the nodes' measurements.

Times are seconds since the log's first frame. Encoder counts are unwrapped (the Feedback
signal wraps at its width) and taken relative to each node's first Feedback.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from omnid.errors import UsageError
from omnid.identify.logs import FrameLog
from omnid.protocol import (
    CanFrame,
    Command,
    CommandAll,
    Feedback,
    Heartbeat,
    Protocol,
    Rejected,
    Request,
    Response,
    Status,
    Sync,
)

#: a log shorter than this cannot show a transient and its steady state, s
MIN_DURATION_S = 1.0
#: set speeds spread less than this (rpm) excite nothing
FLAT_RPM = 1.0
NODES = (1, 2, 3)


@dataclass(frozen=True)
class NodeFeedback:
    """One node's Feedback frames: time (s), counts (unwrapped, from 0), speed (rpm), current
    (A)."""

    t_s: NDArray[np.float64]
    counts: NDArray[np.float64]
    speed_rpm: NDArray[np.float64]
    current_a: NDArray[np.float64]


@dataclass(frozen=True)
class NodeStatus:
    """One node's Status frames: time (s) and terminal voltage (V)."""

    t_s: NDArray[np.float64]
    voltage_v: NDArray[np.float64]


@dataclass(frozen=True)
class LogData:
    """What the replay needs of one log."""

    name: str
    inputs: tuple[tuple[float, CanFrame], ...]
    feedback: dict[int, NodeFeedback]
    status: dict[int, NodeStatus]
    command_rpm: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]]
    duration_s: float
    counts: dict[str, int] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


def _unwrap_counts(raw: NDArray[np.float64], bits: int = 32) -> NDArray[np.float64]:
    span = float(2**bits)
    steps = np.diff(raw)
    steps = (steps + span / 2) % span - span / 2
    return np.concatenate(([0.0], np.cumsum(steps)))


def decode_log(log: FrameLog, protocol: Protocol, counts_bits: int = 32) -> LogData:
    """Decode every frame of ``log``; a clear UsageError when nothing useful decodes."""
    t0 = float(log.times_s[0])
    inputs: list[tuple[float, CanFrame]] = []
    fb: dict[int, list[tuple[float, int, float, float]]] = {n: [] for n in NODES}
    st: dict[int, list[tuple[float, float]]] = {n: [] for n in NODES}
    cmd: dict[int, list[tuple[float, float]]] = {n: [] for n in NODES}
    kinds: Counter[str] = Counter()
    undecoded: Counter[int] = Counter()
    for t_abs, frame in zip(log.times_s, log.frames, strict=True):
        t = float(t_abs) - t0
        typed = protocol.decode(frame)
        if isinstance(typed, Rejected):
            kinds[f"rejected {typed.reason.value}"] += 1
            undecoded[frame.can_id] += 1
            continue
        kinds[type(typed).__name__] += 1
        if isinstance(typed, Command):
            inputs.append((t, frame))
            if typed.node in cmd:
                cmd[typed.node].append((t, float(typed.target_motor_rpm)))
        elif isinstance(typed, CommandAll):
            inputs.append((t, frame))
            for n, rpm in zip(NODES, typed.target_motor_rpm, strict=True):
                cmd[n].append((t, float(rpm)))
        elif isinstance(typed, Request):
            inputs.append((t, frame))
        elif isinstance(typed, Feedback) and typed.node in fb:
            fb[typed.node].append(
                (t, int(typed.encoder_count), float(typed.actual_speed_rpm), float(typed.current_a))
            )
        elif isinstance(typed, Status) and typed.node in st:
            st[typed.node].append((t, float(typed.voltage_v)))
        elif isinstance(typed, (Heartbeat, Response, Sync)):
            pass
    warnings = list(log.warnings)
    name = log.path.name
    ids = ", ".join(f"0x{i:X} ({c})" for i, c in undecoded.most_common(8))
    if not inputs and not any(fb.values()):
        raise UsageError(
            f"{name}: no frame decodes with protocol {protocol.describe()}: "
            f"{sum(undecoded.values())} frames of IDs {ids} did not decode; "
            "is this log from another protocol (set [protocol] dbc/roles or protocol.profile)?"
        )
    if undecoded:
        warnings.append(
            f"{name}: {sum(undecoded.values())} frames did not decode and were ignored "
            f"(IDs {ids}): another node on the bus, or another protocol"
        )
    if not inputs:
        raise UsageError(
            f"{name}: no Command frames decode: the replay needs the host's commands in the log "
            "(record the bus, not only the controllers' frames)"
        )
    feedback: dict[int, NodeFeedback] = {}
    for n, rows in fb.items():
        if len(rows) < 2:
            continue
        a = np.array(rows, dtype=np.float64)
        feedback[n] = NodeFeedback(a[:, 0], _unwrap_counts(a[:, 1], counts_bits), a[:, 2], a[:, 3])
    if not feedback:
        raise UsageError(
            f"{name}: no Feedback frames of nodes 1..3 decode: nothing to compare the model with"
        )
    status = {
        n: NodeStatus(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
        for n, rows in st.items()
        if len(rows) >= 2
    }
    duration = float(log.times_s[-1] - t0)
    if duration < MIN_DURATION_S:
        raise UsageError(
            f"{name}: the log is too short ({duration:.3g} s < {MIN_DURATION_S:g} s): "
            "record steps with their settling (omnid excite records one minute)"
        )
    command_rpm = {
        n: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
        for n, rows in cmd.items()
        if rows
    }
    spread = max((float(np.ptp(v)) for _t, v in command_rpm.values()), default=0.0)
    if spread < FLAT_RPM:
        raise UsageError(
            f"{name}: the log is too flat: the commanded speeds never change (spread "
            f"{spread:.3g} rpm): nothing to identify; record steps, ramps and reversals"
        )
    for n in NODES:
        if n not in feedback:
            warnings.append(f"{name}: no Feedback of node {n}: its wheel is not compared")
    return LogData(
        name,
        tuple(inputs),
        feedback,
        status,
        command_rpm,
        duration,
        dict(kinds),
        tuple(warnings),
    )
