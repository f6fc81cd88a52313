"""``omnid identify LOG... --out DIR``: fit the model's parameters to a robot's own logs."""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any, TextIO

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args, config_from_args
from omnid.errors import UsageError

#: the default keys (omnid.identify.keys.DEFAULT_KEYS, repeated here to keep --help import-light;
#: tests/identify/test_cli.py checks they agree)
DEFAULT_FIT = (
    "motor.resistance_ohm,motor.torque_constant_nm_per_a,drivetrain.bearing_friction_nm,"
    "drivetrain.viscous_friction_nm_s_per_rad,friction.mu_max,friction.slip_velocity_mps,"
    "robot.mass_kg,robot.inertia_kg_m2"
)
_SCIPY_HINT = "pip install 'omnid[identify]'"


def add_parser(subparsers: Any) -> None:
    """Register ``omnid identify``."""
    parser = add_command(
        subparsers,
        "identify",
        SUMMARIES["identify"],
        "Replay the logged commands into the model (its firmware closes its own loop), compare "
        "what the nodes would have sent (wheel speed, current, encoder counts, terminal voltage; "
        "CiA 402: the TPDOs' velocity, position and current) and the poses with the log, and fit "
        "the chosen keys by trust-region least squares. Frames decode with the configured "
        "protocol (protocol.profile dbc: the DBC and its roles; cia402: PDOs and SDOs). "
        "Writes DIR/fitted.toml (an overlay for --config), DIR/report.md and PNG figures. "
        "Ctrl+C writes the best fit so far. See docs/identify.md.",
        [
            "omnid identify run.log --out fit/",
            "omnid identify run.log --poses mocap.csv --holdout other.log --out fit/",
            "omnid identify run.log --poses rosbag2_run/ --pose-topic /mocap/pose --out fit/",
            "omnid identify run.log --fit motor.resistance_ohm,robot.mass_kg --out fit/",
            "omnid identify --config cia402.toml run.log --out fit/   # CANopen drives",
            "omnid run --config fit/fitted.toml",
        ],
    )
    parser.add_argument(
        "logs", nargs="+", type=Path, metavar="LOG", help="candump -L log or omnid record MCAP"
    )
    parser.add_argument(
        "--poses",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="poses of the log of the same position: a CSV t,x,y,heading (s, m, m, rad), an MCAP "
        "file's pose topic, or a ROS 2 bag folder (sqlite3 or mcap storage); repeatable",
    )
    parser.add_argument(
        "--pose-topic",
        metavar="NAME",
        help="the pose topic of an MCAP file or bag (default: its only pose topic)",
    )
    parser.add_argument(
        "--pose-frame",
        metavar="CHILD",
        help="the child frame to read of a transform topic (/tf; default: its only one)",
    )
    parser.add_argument(
        "--pose-offset",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="added to every pose time to put it on the CAN log's clock (default: 0, both logs "
        "on one clock); the poses' measurement delay is estimated on top",
    )
    parser.add_argument(
        "--fit",
        metavar="KEYS",
        default=DEFAULT_FIT,
        help="comma-separated keys to fit; a per-wheel key of one wheel as "
        "motor.resistance_ohm[2], of each wheel as motor.resistance_ohm[*] "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--holdout", type=Path, metavar="LOG", help="a log of another manoeuvre, not fitted"
    )
    parser.add_argument("--out", type=Path, metavar="DIR", required=True, help="output folder")
    parser.add_argument(
        "--starts", type=int, default=2, metavar="N", help="trust-region starts (default: 2)"
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=8,
        metavar="N",
        help="global-stage candidates besides the preset (default: 8)",
    )
    parser.add_argument(
        "--max-evaluations",
        type=int,
        default=12,
        metavar="N",
        help="model evaluations per start (default: 12)",
    )
    parser.add_argument(
        "--no-figures",
        action="store_true",
        help="write fitted.toml and report.md only, no PNG figures (no matplotlib needed)",
    )
    add_config_args(parser)
    parser.set_defaults(handler=run)


class FitProgress:
    """The fit's progress on stderr. On a terminal the trust-region evaluations redraw one line,
    ``omnid identify: [#####-----] 12/50 start 1/2, evaluation 12, cost ... (best ...)``, against
    the most batches the budget allows (the global stage, two per evaluation of every start, the
    final Jacobian); the other lines, and everything when stderr is not a terminal (a log, CI),
    are printed one per line."""

    WIDTH = 20

    def __init__(self, starts: int, max_evaluations: int, stream: TextIO | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.total = 2 + 2 * starts * max_evaluations
        self._open = False

    def __call__(self, text: str) -> None:
        done = re.match(r"start \d+/\d+, evaluation (\d+),", text)
        if self.tty and done:
            n = min(int(done[1]), self.total)
            filled = round(self.WIDTH * n / self.total)
            bar = "#" * filled + "-" * (self.WIDTH - filled)
            self.stream.write(f"\r\033[Komnid identify: [{bar}] {n}/{self.total} {text}")
            self._open = True
        else:
            self.stream.write(("\n" if self._open else "") + f"omnid identify: {text}\n")
            self._open = False
        self.stream.flush()

    def close(self) -> None:
        """End a redrawn line."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False


def run(args: argparse.Namespace) -> int:
    """Fit and write the outputs; exit 130 after Ctrl+C (the best fit so far is written)."""
    try:
        import scipy  # noqa: F401
    except ImportError:
        raise UsageError(f"omnid identify needs scipy: {_SCIPY_HINT}") from None
    from omnid.identify.pose_files import PoseOptions
    from omnid.identify.report import write_outputs
    from omnid.identify.session import identify

    for path in [*args.logs, *([args.holdout] if args.holdout else [])]:
        if not path.is_file():
            raise UsageError(f"{path}: no such file")
    for path in args.poses:
        if not path.exists():
            raise UsageError(f"{path}: no such file or folder")
    if not math.isfinite(args.pose_offset):
        raise UsageError(f"--pose-offset {args.pose_offset}: not a finite number of seconds")
    if args.starts < 1 or args.samples < 0 or args.max_evaluations < 1:
        raise UsageError("--starts and --max-evaluations must be >= 1, --samples >= 0")
    keys = [k.strip() for k in args.fit.split(",") if k.strip()]
    config = config_from_args(args)
    progress = FitProgress(args.starts, args.max_evaluations)
    try:
        ident = identify(
            args.logs,
            config,
            poses=args.poses,
            keys=keys,
            holdout=args.holdout,
            progress=progress,
            samples=args.samples,
            starts=args.starts,
            max_evaluations=args.max_evaluations,
            pose_options=PoseOptions(args.pose_topic, args.pose_frame, args.pose_offset),
        )
    finally:
        progress.close()
    written = write_outputs(ident, args.out, draw=not args.no_figures)
    r = ident.result
    for i, (key, value) in enumerate(r.values.items()):
        lo, hi = r.interval(i)
        flag = "  UNIDENTIFIABLE" if key in r.unidentifiable else ""
        print(f"{key} = {value:.6g}  (95 %: {lo:.4g} .. {hi:.4g}){flag}")
    print(
        f"cost {r.cost:.4g} (preset {r.start_cost:.4g}); wrote {', '.join(map(str, written[:2]))}"
    )
    for w in ident.warnings:
        print(f"omnid identify: warning: {w}", file=sys.stderr)
    return 130 if r.interrupted else 0
