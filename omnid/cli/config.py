"""``omnid config show|check|example``: inspect, validate and document the configuration."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import NO_PRESET, add_command, add_config_args, config_from_args
from omnid.config import DEFAULT_PRESET, load_config, schema_index
from omnid.config.render import EXAMPLE_COMMAND, render_example, render_json, render_toml


def add_parser(subparsers: Any) -> None:
    """Register ``omnid config`` and its three actions."""
    parser = add_command(
        subparsers,
        "config",
        SUMMARIES["config"],
        "Show the merged configuration with the source of every value, check a TOML file, "
        "or print the documented example file.",
        [
            "omnid config show --config /etc/omnid/vcan0.toml --set friction.mu_max=0.3",
            "OMNID_FRICTION__MU_MAX=0.3 omnid config show --json",
            "omnid config check /etc/omnid/vcan0.toml",
            EXAMPLE_COMMAND,
        ],
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    show = add_command(
        actions,
        "show",
        "print the merged configuration, each value with its source",
        "Print the merged configuration as TOML; a comment after each value names its source "
        "(default, preset:NAME, file:PATH, env:VARIABLE or --set).",
        ["omnid config show --config my.toml", "OMNID_BUS__CHANNEL=vcan1 omnid config show --json"],
    )
    add_config_args(show)
    show.add_argument("--json", action="store_true", help="print JSON instead of TOML")
    show.set_defaults(handler=run_show)
    check = add_command(
        actions,
        "check",
        "validate TOML configuration files",
        "Validate each FILE on top of the preset (environment and --set are not used); "
        "exit 0 when all are valid, 2 otherwise.",
        ["omnid config check /etc/omnid/vcan0.toml"],
    )
    check.add_argument("files", metavar="FILE", nargs="+", help="TOML file to validate")
    check.add_argument(
        "--preset",
        metavar="NAME",
        default=DEFAULT_PRESET,
        help=f"preset the file is layered on (default: {DEFAULT_PRESET}; '{NO_PRESET}' for none)",
    )
    check.set_defaults(handler=run_check)
    example = add_command(
        actions,
        "example",
        "print the documented example configuration file",
        "Print every key with its documentation, unit, allowed values and default.",
        [EXAMPLE_COMMAND],
    )
    example.set_defaults(handler=run_example)


def run(args: argparse.Namespace) -> int:
    """Dispatch to the chosen action (``main`` normally calls the action's handler directly)."""
    handler = {"show": run_show, "check": run_check, "example": run_example}[args.action]
    return handler(args)


def run_show(args: argparse.Namespace) -> int:
    cfg = config_from_args(args, env=os.environ)
    sys.stdout.write(render_json(cfg) if args.json else render_toml(cfg))
    return 0


def run_check(args: argparse.Namespace) -> int:
    preset = None if args.preset == NO_PRESET else args.preset
    for file in args.files:
        cfg = load_config(preset=preset, files=[file], env=None, sets=())
        changed = sum(1 for key in cfg if cfg.source(key).startswith("file:"))
        team = ""
        if cfg.team:  # each robot's keys and the channels' frame IDs (docs/team.md)
            from omnid.daemon.from_config import robot_setups

            team = f", a team of {len(robot_setups(cfg))} robots"
        print(f"{file}: ok ({changed} key{'s' if changed != 1 else ''} set{team})")
    return 0


def run_example(args: argparse.Namespace) -> int:
    sys.stdout.write(render_example(schema_index()))
    return 0
