"""The ``omnid`` command line: one module per subcommand, registered in :data:`SUBCOMMANDS`.

Each module ``omnid/cli/<name>.py`` exposes ``add_parser(subparsers)`` (which sets ``handler``
via ``set_defaults``) and ``run(args) -> int``. Exit codes: 0 ok, 1 runtime error,
2 usage or configuration error.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import traceback
from collections.abc import Sequence

from omnid import __version__
from omnid.cli.options import UsageError
from omnid.config import ConfigError

EXIT_OK = 0
EXIT_RUNTIME = 1
EXIT_USAGE = 2

#: Subcommand modules under omnid/cli/, in --help order. Add a line for a new subcommand.
SUBCOMMANDS: tuple[str, ...] = (
    "run",
    "simulate",
    "sweep",
    "plot",
    "config",
    "query",
    "monitor",
    "record",
    "control",
)

_EPILOG = """\
exit codes: 0 ok, 1 runtime error, 2 usage or configuration error
configuration: see `omnid config show --help`; environment OMNID_SECTION__KEY=VALUE (TOML syntax)
example:
  omnid simulate --preset paper --duration 5 --out out/"""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="omnid",
        description="Emulator of the motor controllers of a three-wheeled omnidirectional robot, "
        "driven by a wheel-slip physics model.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"omnid {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        module = importlib.import_module(f"omnid.cli.{name}")
        module.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (never raises SystemExit itself)."""
    logging.basicConfig(level=logging.WARNING, format="omnid: %(levelname)s %(name)s: %(message)s")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        code: int = args.handler(args)
    except (ConfigError, UsageError) as exc:
        print(f"omnid {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("omnid: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"omnid: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except Exception:  # noqa: BLE001 - a bug: show it, exit 1
        traceback.print_exc()
        return EXIT_RUNTIME
    return code
