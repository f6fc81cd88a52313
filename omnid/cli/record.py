"""``omnid record FILE``: write live state records as a CSV trace (simulate's format) or MCAP."""

from __future__ import annotations

import argparse
import collections
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Protocol, TextIO

import can
import numpy as np
import zenoh

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args, config_from_args
from omnid.config import Config
from omnid.errors import OperationError, UsageError
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    robot_name,
    session_spec,
)
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.session import open_session
from omnid.telemetry.state_record import flatten
from omnid.trace import TRACE_COLUMNS, TraceWriter

_FOXGLOVE_HINT = "pip install 'omnid[foxglove]'"


def add_parser(subparsers: Any) -> None:
    """Register ``omnid record``."""
    parser = add_command(
        subparsers,
        "record",
        SUMMARIES["record"],
        "Subscribe to omnid/<robot>/state (and events) and record until Ctrl+C, SIGTERM, "
        "--duration or --count. CSV: one trace row per record; `omnid plot FILE.csv` draws it "
        "like a simulate trace. MCAP (--format mcap, or a .mcap file name; needs the foxglove "
        "extra): the channels of `omnid run --foxglove` (pose, /tf, scene, signals, log, and "
        "with --can-frames the raw CAN frames), for Foxglove or the mcap package.",
        [
            "omnid record run.csv",
            "omnid record run.csv --duration 10",
            "omnid record --format mcap run.mcap --duration 10",
            "omnid record run.mcap --can-frames --set bus.channel=vcan0",
            "omnid record --recover run.mcap   # a recording whose recorder was killed",
        ],
    )
    parser.add_argument("file", type=Path, metavar="FILE", help="file to write (.csv or .mcap)")
    parser.add_argument(
        "--format",
        choices=("csv", "mcap"),
        default=None,
        help="file format (default: mcap for a .mcap file name, else csv)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="stop after S wall-clock seconds"
    )
    parser.add_argument("--count", type=int, default=None, metavar="N", help="stop after N records")
    parser.add_argument(
        "--can-frames",
        action="store_true",
        help="MCAP: also record the raw CAN frames, from a bus of its own on bus.interface / "
        "bus.channel (socketcan, socketcand; not the in-process virtual bus of another process)",
    )
    parser.add_argument(
        "--recover",
        action="store_true",
        help="rewrite FILE, an MCAP file whose recorder was killed, into FILE.recovered.mcap",
    )
    add_zenoh_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=run)


def record_row(record: dict[str, Any]) -> np.ndarray:
    """One trace row (TRACE_COLUMNS order) from a state record; missing values are NaN."""
    flat = flatten(record)
    return np.array([_float(flat.get(name)) for name in TRACE_COLUMNS])


def _float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else float("nan")


class _Sink(Protocol):
    def state(self, record: dict[str, Any]) -> None: ...
    def event(self, record: dict[str, Any]) -> None: ...
    def close(self) -> None: ...


def world_paths(path: Path) -> tuple[Path, Path]:
    """The ball and world-event CSVs beside trace ``path``: ``run.ball.csv``, ``run.events.csv``."""
    return path.with_suffix(".ball.csv"), path.with_suffix(".events.csv")


class _CsvSink:
    """Trace rows; on a field also the ball (``FILE.ball.csv``, the columns of simulate's
    ``ball.csv``) and the world's events (``FILE.events.csv``, as simulate's ``events.csv``),
    opened at the first world record or event. Other events are not part of the trace format."""

    def __init__(self, path: Path) -> None:
        self.writer = TraceWriter(path).__enter__()
        self.ball_path, self.events_path = world_paths(path)
        self._ball: TextIO | None = None
        self._events: TextIO | None = None

    def state(self, record: dict[str, Any]) -> None:
        self.writer.write(record_row(record))

    def world_record(self, record: dict[str, Any]) -> None:
        from omnid.offline.world_play import BALL_COLUMNS

        ball = record.get("ball")
        if not isinstance(ball, dict):
            return
        if self._ball is None:
            self._ball = self.ball_path.open("w", encoding="utf-8")
            self._ball.write(",".join(BALL_COLUMNS) + "\n")
        row = [_float(record.get("t_s")), *(_float(ball.get(c)) for c in BALL_COLUMNS[1:-1])]
        row.append(1.0 if ball.get("in_goal") else 0.0)
        self._ball.write(",".join(f"{v:.9g}" for v in row) + "\n")

    def event(self, record: dict[str, Any]) -> None:
        if record.get("source") != "world":
            return
        if self._events is None:
            self._events = self.events_path.open("w", encoding="utf-8")
            self._events.write("t_s,kind,a,b,value\n")
        t_s, value = _float(record.get("t_s")), _float(record.get("value"))
        a, b = (str(record.get(k, "")).replace(",", " ") for k in ("a", "b"))
        self._events.write(f"{t_s:.9g},{record.get('kind', '')},{a},{b},{value:.9g}\n")

    def close(self) -> None:
        self.writer.__exit__(None, None, None)
        for f in (self._ball, self._events):
            if f is not None:
                f.close()


def _mcap_sink(path: Path, robot: str, config: Config) -> Any:
    try:
        from omnid.foxglove.channels import robot_shape
        from omnid.foxglove.mcap_file import McapRecording
        from omnid.foxglove.params import FoxgloveParams
    except ImportError as exc:
        raise OperationError(
            f"MCAP needs the foxglove extra ({exc.name}): {_FOXGLOVE_HINT}"
        ) from None
    fg: FoxgloveParams = config.build(FoxgloveParams)
    field = (fg.field_min_m, fg.field_max_m)
    shape = robot_shape(config.robot_params())
    world = _world_shape(config)
    return McapRecording(path, robot, shape, field, fg.pose_rate_hz, fg.signals_rate_hz, world)


def _world_shape(config: Config) -> Any:
    """The world scene's shape and ball radius from the recorder's own configuration (the
    daemon's field), or None with ``field.preset = "none"``."""
    from omnid.foxglove.scene import WorldShape
    from omnid.physics.world_layout import static_obstacles
    from omnid.physics.world_params import BallParams, FieldParams

    f = config.build(FieldParams)
    if not f.enabled:
        return None
    rows, _names = static_obstacles(f)
    obstacles = tuple(tuple(float(v) for v in row) for row in rows)
    shape = WorldShape(f.length_m / 2, f.width_m / 2, f.margin_m, f.goal_height_m, obstacles)
    return shape, config.build(BallParams).radius_m


class _FrameTap:
    """Raw CAN frames from a bus of the recorder's own, read by a thread into a bounded deque."""

    def __init__(self, config: Config) -> None:
        from omnid.daemon.busio import BusSpec
        from omnid.daemon.params import BusParams
        from omnid.profiles import configured_drive

        bus = config.build(BusParams)
        # None: the profile's frames are recorded raw
        self.protocol = configured_drive(config).frame_decoder()
        try:
            self.bus = BusSpec(bus.interface, bus.channel, dict(bus.kwargs)).open()
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise OperationError(
                f"--can-frames: cannot open {bus.interface}:{bus.channel} ({exc})"
            ) from None
        self.frames: collections.deque[Any] = collections.deque(maxlen=65536)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="omnid-record-can", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(0.1)
            if msg is not None:
                self.frames.append(msg)

    def drain(self, sink: Any, t_ref_s: float, wall_ref_s: float, span_s: float) -> None:
        """Log the frames read so far, timed from the latest state record (within ``span_s``)."""
        from omnid.daemon.busio import from_message
        from omnid.foxglove.can_frames import frame_message

        while self.frames:
            msg = self.frames.popleft()
            t_s = t_ref_s + min(max(msg.timestamp - wall_ref_s, 0.0), span_s)
            sink.frame(frame_message(from_message(msg), self.protocol, t_s))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self.bus.shutdown()


def run(args: argparse.Namespace) -> int:
    """Record until stopped; prints the number of records written."""
    if args.recover:
        return _recover(args.file)
    fmt = args.format or ("mcap" if args.file.suffix.lower() == ".mcap" else "csv")
    if args.can_frames and fmt != "mcap":
        raise UsageError("--can-frames needs --format mcap (the CSV trace has no frames)")
    config = config_from_args(args)
    params = config.build(TelemetryParams)
    robot = robot_name(args, params)
    session = open_session(session_spec(args, params, daemon=False))
    sink: _Sink = _mcap_sink(args.file, robot, config) if fmt == "mcap" else _CsvSink(args.file)
    tap = _FrameTap(config) if args.can_frames else None
    stop = threading.Event()
    restore = _on_sigterm(stop)
    try:
        with session:
            rows = _loop(session, robot, sink, tap, args, stop, 1.0 / params.state_rate_hz)
    finally:
        restore()
        if tap is not None:
            tap.close()
        sink.close()
    print(f"omnid: {rows} records written to {args.file}", file=sys.stderr)
    return 0


def _loop(
    session: zenoh.Session,
    robot: str,
    sink: _Sink,
    tap: _FrameTap | None,
    args: argparse.Namespace,
    stop: threading.Event,
    record_period_s: float,
) -> int:
    state = session.declare_subscriber(f"omnid/{robot}/state", zenoh.handlers.FifoChannel(4096))
    events = session.declare_subscriber(f"omnid/{robot}/events", zenoh.handlers.FifoChannel(1024))
    world = session.declare_subscriber(f"omnid/{robot}/world", zenoh.handlers.FifoChannel(1024))
    start = time.monotonic()
    rows, t_ref, wall_ref = 0, 0.0, time.time()
    try:
        while not stop.is_set() and (
            args.duration is None or time.monotonic() - start < args.duration
        ):
            if args.count is not None and rows >= args.count:
                break
            while (sample := events.try_recv()) is not None:
                value = decode_value(sample)
                if isinstance(value, dict):
                    sink.event(value)
            while (sample := world.try_recv()) is not None:
                value = decode_value(sample)
                if isinstance(value, dict) and hasattr(sink, "world_record"):
                    sink.world_record(value)
            sample = state.try_recv()
            if sample is None:
                time.sleep(0.005)
                continue
            value = decode_value(sample)
            if isinstance(value, dict) and "pose" in value:
                if tap is not None:
                    tap.drain(sink, t_ref, wall_ref, record_period_s)
                    t_ref, wall_ref = float(value["t_s"]), time.time()
                sink.state(value)
                rows += 1
    except KeyboardInterrupt:
        pass
    return rows


def _on_sigterm(stop: threading.Event) -> Any:
    """SIGTERM ends the recording cleanly (the file is closed); returns the undo."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    return lambda: signal.signal(signal.SIGTERM, previous)


def _recover(path: Path) -> int:
    try:
        from omnid.foxglove.mcap_file import recover, recovered_path
    except ImportError as exc:
        raise OperationError(
            f"--recover needs the foxglove extra ({exc.name}): {_FOXGLOVE_HINT}"
        ) from None
    if not path.is_file():
        raise UsageError(f"--recover {path}: no such file")
    out = recovered_path(path)
    copied = recover(path, out)
    print(f"omnid: {copied} messages of {path} recovered into {out}", file=sys.stderr)
    return 0
