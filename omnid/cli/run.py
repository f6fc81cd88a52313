"""``omnid run``: emulate the three motor controllers on a CAN bus (the daemon)."""

from __future__ import annotations

import argparse
import logging
import os
from typing import Any

from omnid.cli.commands import SUMMARIES
from omnid.cli.options import add_command, add_config_args, config_from_args
from omnid.config import Config, ConfigError
from omnid.config.render import render_toml
from omnid.config.team import merge_entries, parse_robot_option
from omnid.daemon.from_config import robot_setups, setup_from_config
from omnid.daemon.params import parse_bus_args
from omnid.daemon.runner import run_daemon
from omnid.daemon.service import ServiceProvider, load_providers
from omnid.profiles import PROFILES
from omnid.sdnotify import SdNotifier

log = logging.getLogger("omnid.daemon")

_EXAMPLES = [
    "omnid run                                   # socketcan vcan0, real time",
    "omnid run --interface virtual               # no kernel CAN needed (in-process bus)",
    "omnid run --channel can1 --bus-arg bitrate=1000000 --config /etc/omnid/can1.toml",
    "omnid run --lockstep                        # one feedback period per received Sync",
    "omnid run --time-scale 0.1 -v               # slow motion for a loaded CI machine",
    "omnid run --profile cia402 --lockstep       # CANopen CiA 402 drives; 1 ms per SYNC",
    "omnid run --robot a=vcan0 --robot b=vcan1   # a team: robots a and b (docs/team.md)",
    "omnid run --robot a=vcan0 --robot b=vcan0@0x20   # two robots on one bus, IDs moved",
]


def _providers() -> list[ServiceProvider]:
    return load_providers()


def add_parser(subparsers: Any) -> None:
    """Register ``omnid run``."""
    parser = add_command(
        subparsers,
        "run",
        SUMMARIES["run"],
        "Attach to a python-can bus and answer as the robot's three motor controllers, "
        "byte for byte, driven by the physics model. SIGINT/SIGTERM stop it gracefully "
        "(a second SIGINT forces exit); counters are printed on exit.",
        _EXAMPLES,
    )
    add_config_args(parser)
    bus = parser.add_argument_group("bus (override the [bus] section)")
    bus.add_argument("--interface", help="python-can interface (default socketcan)")
    bus.add_argument("--channel", help="python-can channel (default vcan0)")
    bus.add_argument(
        "--bus-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra python-can bus argument, value parsed (int, float, bool, "
        "none, else text); repeatable",
    )
    clock = parser.add_argument_group("clock (override the [daemon] section)")
    clock.add_argument(
        "--time-scale",
        type=float,
        metavar="X",
        help="simulated seconds per wall second (default 1)",
    )
    clock.add_argument(
        "--lockstep",
        action="store_const",
        const=True,
        default=None,
        help="advance time only on received Sync frames",
    )
    parser.add_argument(
        "--profile",
        choices=PROFILES,
        help="drive profile (override protocol.profile): dbc, or cia402 for CANopen drives",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    for provider in _providers():
        provider.add_arguments(parser)
    parser.set_defaults(handler=run)


def _overrides(args: argparse.Namespace, providers: list[ServiceProvider]) -> dict[str, object]:
    """Every config key the command line sets: the bus, clock and profile options, then each
    service's (``--socketcand``, ``--foxglove``, ``--allow-control``, ``--robot NAME``)."""
    pairs: dict[str, object] = {
        "bus.interface": args.interface,
        "bus.channel": args.channel,
        "daemon.time_scale": args.time_scale,
        "daemon.lockstep": args.lockstep,
        "protocol.profile": args.profile,
    }
    out = {k: v for k, v in pairs.items() if v is not None}
    for provider in providers:
        out.update(provider.overrides(args))
    return out


def _with_team_options(config: Config, items: list[str]) -> Config:
    """``--robot NAME=CHANNEL[@ID_OFFSET]`` items laid over the ``[team]`` robots."""
    options = [parse_robot_option(item) for item in items if "=" in item]
    if not options:
        return config
    if len(options) != len(items):
        name = next(item for item in items if "=" not in item)
        raise ConfigError(
            f"--robot {name}: a team's robots are NAME=CHANNEL[@ID_OFFSET] (a bare NAME "
            "renames the single robot)",
            key="--robot",
        )
    return config.with_team(merge_entries(config.team, options))


def run(args: argparse.Namespace) -> int:
    """Load the config, build the daemon and its services, run until a signal.

    A bad ``--bus-arg`` or configuration raises (exit 2); a bus or service that cannot start
    exits 1.
    """
    logging.getLogger("omnid").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    providers = _providers()
    config = config_from_args(args)
    overrides = _overrides(args, providers)
    if overrides:
        config = config.override(overrides, "command line")
    config = _with_team_options(config, args.robot or [])
    if log.isEnabledFor(logging.DEBUG):  # every value with its source
        log.debug("configuration:\n%s", render_toml(config))
    bus_kwargs = parse_bus_args(args.bus_arg, "--bus-arg")
    robots = robot_setups(config)
    services = [svc for p in providers if (svc := p.create(args, config, robots)) is not None]
    setup = setup_from_config(
        config,
        robots=robots,
        bus_kwargs=bus_kwargs,
        services=services,
        notifier=SdNotifier.from_env(os.environ),
    )
    return run_daemon(setup)
