"""The ``omnid`` command line: one module per subcommand, registered in :data:`SUBCOMMANDS`.

Each module ``omnid/cli/<name>.py`` exposes ``add_parser(subparsers)`` (which builds its parser
with :func:`omnid.cli.options.add_command` and sets ``handler`` via ``set_defaults``) and
``run(args) -> int``. A subcommand signals failure by raising an :class:`omnid.errors.OmnidError`;
:func:`main` is the one place that turns exceptions into exit codes (:data:`EXIT_CODES`).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import traceback
from collections.abc import Sequence

from omnid import __version__
from omnid.cli.options import PROG_DEST
from omnid.errors import ConfigurationError, OmnidError, UsageError

EXIT_OK = 0
EXIT_RUNTIME = 1
EXIT_USAGE = 2
#: Ctrl+C while a subcommand runs (128 + SIGINT), as a shell reports it.
EXIT_INTERRUPTED = 130

#: What each documented exit code means (the --help epilog and README say this sentence).
EXIT_MEANINGS: dict[int, str] = {
    EXIT_OK: "ok",
    EXIT_RUNTIME: "runtime error",
    EXIT_USAGE: "usage or configuration error",
}

#: Exit code of each kind of error, first match wins; any other OmnidError is a runtime error.
EXIT_CODES: tuple[tuple[type[OmnidError], int], ...] = (
    (UsageError, EXIT_USAGE),
    (ConfigurationError, EXIT_USAGE),
)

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
    "drive",
    "excite",
    "cia402",
)


def exit_codes_sentence() -> str:
    """``0 ok, 1 runtime error, 2 usage or configuration error`` (from :data:`EXIT_MEANINGS`)."""
    return ", ".join(f"{code} {meaning}" for code, meaning in EXIT_MEANINGS.items())


def exit_code(exc: OmnidError) -> int:
    """The exit code for an error a subcommand raised (:data:`EXIT_CODES`)."""
    return next((code for kind, code in EXIT_CODES if isinstance(exc, kind)), EXIT_RUNTIME)


_EPILOG = f"""\
exit codes: {exit_codes_sentence()}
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
    """Run the command line; returns the exit code (never raises SystemExit itself).

    An :class:`OmnidError` is printed as ``omnid SUBCOMMAND: error: MESSAGE`` without a
    traceback; any other exception is a bug and shows its traceback (exit 1).
    """
    logging.basicConfig(level=logging.WARNING, format="omnid: %(levelname)s %(name)s: %(message)s")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    prog: str = getattr(args, PROG_DEST)
    try:
        code: int = args.handler(args)
    except OmnidError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return exit_code(exc)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # e.g. an output folder that cannot be written
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_RUNTIME
    except Exception:  # noqa: BLE001 - a bug: show it, exit 1
        traceback.print_exc()
        return EXIT_RUNTIME
    return code
