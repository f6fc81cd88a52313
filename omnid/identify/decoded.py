"""A frame log decoded with the configured DBC protocol: the host's inputs and the nodes'
measurements (the CiA 402 profile's logs: :mod:`omnid.identify.cia402_log`).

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
class Measured:
    """One measured signal of one node (wheel ``node``): a residual block's samples.

    ``name`` is the block (``speed`` rpm, ``counts`` from 0, ``current`` A, ``voltage`` V).
    """

    name: str
    node: int
    t_s: NDArray[np.float64]
    values: NDArray[np.float64]


@dataclass(frozen=True)
class LogData:
    """What the replay needs of one log: the host's frames, the nodes' measured signals.

    ``feedback`` and ``status`` are the DBC frames (empty for other profiles); ``measured`` is
    what every profile's log gives the residuals.
    """

    name: str
    inputs: tuple[tuple[float, CanFrame], ...]
    feedback: dict[int, NodeFeedback]
    status: dict[int, NodeStatus]
    command_rpm: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]]
    duration_s: float
    counts: dict[str, int] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    measured: tuple[Measured, ...] = ()

    @property
    def end_s(self) -> float:
        """The last measured sample or input, s."""
        ends = [float(m.t_s[-1]) for m in self.measured] + [self.inputs[-1][0]]
        return max(ends)


def frames_text(undecoded: Counter[int]) -> str:
    """``N frames of IDs 0x181 (300), ...`` (the eight most frequent)."""
    ids = ", ".join(f"0x{i:X} ({c})" for i, c in undecoded.most_common(8))
    return f"{sum(undecoded.values())} frames of IDs {ids}"


def check_excitation(
    name: str,
    duration_s: float,
    command_rpm: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]],
) -> None:
    """UsageError for a log too short, or whose commanded speeds never change."""
    if duration_s < MIN_DURATION_S:
        raise UsageError(
            f"{name}: the log is too short ({duration_s:.3g} s < {MIN_DURATION_S:g} s): "
            "record steps with their settling (omnid excite records one minute)"
        )
    spread = max((float(np.ptp(v)) for _t, v in command_rpm.values()), default=0.0)
    if spread < FLAT_RPM:
        raise UsageError(
            f"{name}: the log is too flat: the commanded speeds never change (spread "
            f"{spread:.3g} rpm): nothing to identify; record steps, ramps and reversals"
        )


def unwrap_counts(raw: NDArray[np.float64], bits: int = 32) -> NDArray[np.float64]:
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
    other = (
        "is this log from another protocol (set [protocol] dbc/roles, or protocol.profile = "
        '"cia402" for CANopen drives)?'
    )
    if not inputs and not any(fb.values()):
        raise UsageError(
            f"{name}: no frame decodes with protocol {protocol.describe()}: "
            f"{frames_text(undecoded)} did not decode; {other}"
        )
    if not any(fb.values()) and undecoded:
        reasons = ", ".join(sorted(k.removeprefix("rejected ") for k in kinds if "rejected" in k))
        raise UsageError(
            f"{name}: no Feedback frame decodes with protocol {protocol.describe()}: "
            f"{frames_text(undecoded)} did not decode ({reasons}); {other}"
        )
    if undecoded:
        warnings.append(
            f"{name}: {frames_text(undecoded)} did not decode and were ignored: "
            "another node on the bus, or another protocol"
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
        feedback[n] = NodeFeedback(a[:, 0], unwrap_counts(a[:, 1], counts_bits), a[:, 2], a[:, 3])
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
    command_rpm = {
        n: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
        for n, rows in cmd.items()
        if rows
    }
    check_excitation(name, duration, command_rpm)
    measured = [
        Measured(block, n, f.t_s, values)
        for n, f in sorted(feedback.items())
        for block, values in (
            ("speed", f.speed_rpm),
            ("current", f.current_a),
            ("counts", f.counts),
        )
    ]
    measured += [Measured("voltage", n, s.t_s, s.voltage_v) for n, s in sorted(status.items())]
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
        tuple(measured),
    )
