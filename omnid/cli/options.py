"""Shared command-line helpers: subcommand parsers with examples, and the configuration options."""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from omnid.errors import UsageError

if TYPE_CHECKING:
    from omnid.config import Config

__all__ = [
    "NO_PRESET",
    "PROG_DEST",
    "UsageError",
    "add_command",
    "add_command_args",
    "add_config_args",
    "config_from_args",
]

NO_PRESET = "none"
#: Namespace attribute holding the program name of the chosen subcommand (``omnid simulate``,
#: ``omnid config check``) for error messages. Not ``command``: ``--command`` would overwrite it.
PROG_DEST = "_omnid_prog"


def add_command(
    subparsers: Any, name: str, summary: str, description: str, examples: Sequence[str]
) -> argparse.ArgumentParser:
    """A subcommand parser whose ``--help`` ends with usage examples (every subcommand has one).

    It records its program name under :data:`PROG_DEST`, so that ``main`` prefixes errors
    with the innermost subcommand's name.
    """
    epilog = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    parser: argparse.ArgumentParser = subparsers.add_parser(
        name,
        help=summary,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(**{PROG_DEST: parser.prog})
    return parser


def add_config_args(parser: argparse.ArgumentParser) -> None:
    """Add ``--preset NAME``, ``--config FILE`` (repeatable) and ``--set section.key=VALUE``."""
    from omnid.config import DEFAULT_PRESET  # here: importing omnid.cli loads no physics

    group = parser.add_argument_group(
        "configuration",
        "layers, later wins: defaults < --preset < --config files (in order) < "
        "OMNID_SECTION__KEY environment variables < --set",
    )
    group.add_argument(
        "--preset",
        metavar="NAME",
        default=DEFAULT_PRESET,
        help=f"named preset shipped with omnid (default: {DEFAULT_PRESET}; '{NO_PRESET}' for none)",
    )
    group.add_argument(
        "--config",
        metavar="FILE",
        action="append",
        default=[],
        help="TOML configuration file; repeat to layer several",
    )
    group.add_argument(
        "--set",
        metavar="SECTION.KEY=VALUE",
        action="append",
        default=[],
        dest="set",
        help="override one key, VALUE in TOML syntax (e.g. friction.mu_max=0.3); repeatable",
    )


def config_from_args(args: argparse.Namespace, env: Mapping[str, str] | None = None) -> Config:
    """Load the configuration selected by :func:`add_config_args` options (and ``os.environ``)."""
    from omnid.config import load_config

    preset = None if args.preset == NO_PRESET else args.preset
    return load_config(
        preset=preset,
        files=list(args.config),
        env=os.environ if env is None else env,
        sets=list(args.set),
    )


def add_command_args(parser: argparse.ArgumentParser, duration_s: float = 5.0) -> None:
    """``--command VX,VY,OMEGA``, ``--duration S`` and ``--sample-period S`` (simulate, sweep)."""
    parser.add_argument(
        "--command",
        metavar="VX,VY,OMEGA",
        default="2,0,0",
        help="body-velocity command in the robot frame, m/s, m/s, rad/s (default: 2,0,0)",
    )
    parser.add_argument(
        "--duration",
        metavar="S",
        type=float,
        default=duration_s,
        help=f"simulated time from rest, s (default: {duration_s:g})",
    )
    parser.add_argument(
        "--sample-period",
        metavar="S",
        type=float,
        default=0.001,
        help="sampling period, a multiple of the controller period, s (default: 0.001)",
    )
