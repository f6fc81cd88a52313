"""``omnid excite``: send an identification manoeuvre to a robot's three controllers and record
the bus into a ``candump -L`` log, the log ``omnid identify`` reads.

The manoeuvre (steps, ramps and chirps per wheel and per body direction) is designed by
:mod:`omnid.offline.excitation`; this module sends it, one command per wheel every ``--period-s``,
records every frame sent and received with python-can's ``CanutilsLogWriter``, and ends with
zero speed commands, also on Ctrl+C. With ``--lockstep`` it also sends the Sync frames that
advance ``omnid run --lockstep`` (one per feedback period) and stamps the log in simulated time.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from omnid.cli.bus_options import add_bus_args
from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args
from omnid.errors import UsageError

_EXAMPLES = [
    "omnid excite --interface virtual --channel robot --log run1.log   # an emulator in-process",
    "omnid excite --channel vcan0 --lockstep --duration-s 20 --log run1.log",
    "omnid excite --channel can0 --i-have-space --max-speed-mps 0.3 --log floor.log",
    "omnid identify run1.log --out fit/   # then fit the model to the log",
]

#: the words of ``--axes`` and ``--patterns`` (kept here so that --help imports no numpy)
AXES = ("wheel1", "wheel2", "wheel3", "vx", "vy", "omega")
PATTERNS = ("step", "ramp", "chirp")


def add_parser(subparsers: Any) -> None:
    """Register ``omnid excite``."""
    parser = add_command(
        subparsers,
        "excite",
        SUMMARIES["excite"],
        "Send steps, ramps and chirps to each wheel and in each body direction (vx, vy, omega) "
        "as speed commands every --period-s, within the speed and duration limits, and record "
        "every frame on the bus into a `candump -L` log (--log) for `omnid identify`. The "
        "robot is stopped (zero speed commands for --stop-s) at the end and on Ctrl+C. The "
        "commands use the configuration's protocol (omnid's DBC by default; protocol.dbc, "
        "protocol.id_offset and the roles). A real robot moves: on any bus but the `virtual` "
        "interface or a vcan channel, excite refuses to start without --i-have-space.",
        _EXAMPLES,
    )
    bus = add_bus_args(parser)
    bus.add_argument(
        "--i-have-space",
        action="store_true",
        help="confirm that the robot stands free with room to move (needed on any bus but "
        "the virtual interface or a vcan channel)",
    )
    bus.add_argument(
        "--lockstep",
        action="store_true",
        help="the emulator runs `omnid run --lockstep`: send one Sync per feedback period, wait "
        "for its feedback, and stamp the log in simulated time",
    )
    bus.add_argument(
        "--lockstep-timeout-s",
        type=float,
        default=10.0,
        help="lockstep: give up when a Sync's Feedback takes longer, s (10)",
    )
    out = parser.add_argument_group("recording")
    out.add_argument("--log", type=Path, default=Path("excite.log"), help="log file (excite.log)")
    out.add_argument("--overwrite", action="store_true", help="replace an existing log file")
    man = parser.add_argument_group("manoeuvre and limits")
    man.add_argument("--duration-s", type=float, default=60.0, help="manoeuvre length, s (60)")
    man.add_argument("--period-s", type=float, default=0.01, help="command period, s (0.01)")
    man.add_argument(
        "--max-motor-rpm", type=float, default=1000.0, help="set speed limit per motor (1000)"
    )
    man.add_argument("--max-speed-mps", type=float, default=0.5, help="body speed limit, m/s (0.5)")
    man.add_argument(
        "--max-yaw-rate-radps", type=float, default=1.5, help="yaw rate limit, rad/s (1.5)"
    )
    man.add_argument("--chirp-start-hz", type=float, default=0.2, help="chirp start (0.2)")
    man.add_argument("--chirp-end-hz", type=float, default=3.0, help="chirp end (3)")
    man.add_argument(
        "--patterns", default=",".join(PATTERNS), help=f"patterns, in order ({','.join(PATTERNS)})"
    )
    man.add_argument("--axes", default=",".join(AXES), help=f"axes, in order ({','.join(AXES)})")
    man.add_argument("--stop-s", type=float, default=0.5, help="zero commands at the end, s (0.5)")
    add_config_args(parser)
    parser.set_defaults(handler=run)


def check_space(interface: str, channel: str, confirmed: bool) -> None:
    """Refuse (:class:`UsageError`, exit 2) a bus that may reach a real robot, unless confirmed.

    >>> check_space("virtual", "robot", False)
    >>> check_space("socketcan", "vcan0", False)
    >>> check_space("socketcan", "can0", True)
    """
    if confirmed or interface == "virtual" or channel.startswith("vcan"):
        return
    raise UsageError(
        f"{interface}:{channel} may be a real robot, and the manoeuvre drives it at up to "
        "--max-speed-mps in every direction: put it where it can move freely (or lift its "
        "wheels off the floor), stay clear, and confirm with --i-have-space"
    )


def _words(text: str, option: str, known: tuple[str, ...]) -> list[str]:
    words = [w.strip() for w in text.split(",") if w.strip()]
    unknown = [w for w in words if w not in known]
    if unknown or not words:
        raise UsageError(f"{option}: unknown or none {unknown}; known: {','.join(known)}")
    return words


def run(args: argparse.Namespace) -> int:
    """Check the bus and the limits, then send the manoeuvre while recording."""
    from omnid.cli import excite_session  # heavy: numpy, physics, python-can

    check_space(
        "socketcand" if args.socketcand else args.interface, args.channel, args.i_have_space
    )
    patterns = _words(args.patterns, "--patterns", PATTERNS)
    axes = _words(args.axes, "--axes", AXES)
    if args.log.exists() and not args.overwrite:
        raise UsageError(f"{args.log} exists: choose another --log or add --overwrite")
    if not args.lockstep_timeout_s > 0.0:
        raise UsageError(f"--lockstep-timeout-s must be > 0, got {args.lockstep_timeout_s!r}")
    if not args.stop_s >= 0.0:
        raise UsageError(f"--stop-s must be >= 0, got {args.stop_s!r}")
    return excite_session.excite(args, patterns, axes)
