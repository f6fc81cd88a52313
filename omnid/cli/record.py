"""``omnid record FILE.csv``: write live state records in the ``omnid simulate`` trace format."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from omnid.cli.options import add_command, add_config_args
from omnid.cli.telemetry_options import params_from_args
from omnid.telemetry.client import (
    add_zenoh_args,
    decode_value,
    robot_name,
    session_spec,
)
from omnid.telemetry.record import flatten
from omnid.telemetry.session import open_session
from omnid.trace import TRACE_COLUMNS, TraceWriter


def add_parser(subparsers: Any) -> None:
    """Register ``omnid record``."""
    parser = add_command(
        subparsers,
        "record",
        "record live telemetry to a CSV trace (same format as simulate)",
        "Subscribe to omnid/<robot>/state and append one trace row per record until Ctrl+C, "
        "--duration or --count. `omnid plot FILE.csv` draws it like a simulate trace.",
        [
            "omnid record run.csv",
            "omnid record run.csv --duration 10",
            "omnid record run.csv --count 500 --robot robot2",
        ],
    )
    parser.add_argument("file", type=Path, metavar="FILE.csv", help="trace file to write")
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="stop after S wall-clock seconds"
    )
    parser.add_argument("--count", type=int, default=None, metavar="N", help="stop after N records")
    add_zenoh_args(parser)
    add_config_args(parser)
    parser.set_defaults(handler=run)


def record_row(record: dict[str, Any]) -> np.ndarray:
    """One trace row (TRACE_COLUMNS order) from a state record; missing values are NaN."""
    flat = flatten(record)
    return np.array([_float(flat.get(name)) for name in TRACE_COLUMNS])


def _float(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else float("nan")


def run(args: argparse.Namespace) -> int:
    """Record until stopped; prints the number of rows written."""
    params = params_from_args(args)
    robot = robot_name(args, params)
    session = open_session(session_spec(args, params, daemon=False))
    rows = 0
    with session, TraceWriter(args.file) as writer:
        sub = session.declare_subscriber(f"omnid/{robot}/state", zenoh.handlers.FifoChannel(4096))
        start = time.monotonic()
        try:
            while args.duration is None or time.monotonic() - start < args.duration:
                if args.count is not None and rows >= args.count:
                    break
                sample = sub.try_recv()
                if sample is None:
                    time.sleep(0.005)
                    continue
                value = decode_value(sample)
                if isinstance(value, dict) and "pose" in value:
                    writer.write(record_row(value))
                    rows += 1
        except KeyboardInterrupt:
            pass
    print(f"omnid: {rows} rows written to {args.file}", file=sys.stderr)
    return 0
