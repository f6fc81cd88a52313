"""Plugs telemetry into ``omnid run``: its options, and the service built from them.

Options: ``--allow-control``, ``--scenario FILE``, ``--robot NAME``, ``--no-telemetry``,
``--zenoh-config FILE``, ``--zenoh-listen``, ``--zenoh-connect``. ``--allow-control`` and a
bare ``--robot NAME`` set config keys (``telemetry.allow_control``, ``telemetry.robot_name``,
source "command line"); the others are read from the namespace.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from omnid.config import Config, ConfigError
from omnid.daemon.service import ServiceProvider
from omnid.telemetry.client import add_zenoh_args, given_robot_name, session_spec
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.scenario import Scenario, ScenarioError, load_scenario
from omnid.telemetry.service import TelemetryService, check_state_rate
from omnid.telemetry.session import SessionSpec
from omnid.telemetry.team import TeamTelemetry

if TYPE_CHECKING:
    from omnid.daemon.composition import RobotSetup


class TelemetryProvider:
    """The :class:`~omnid.daemon.service.ServiceProvider` of the telemetry service."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add the telemetry options to the ``omnid run`` parser."""
        add_zenoh_args(parser, daemon=True)
        group = parser.add_argument_group("control and scenarios")
        group.add_argument(
            "--allow-control",
            action="store_const",
            const=True,
            default=None,
            help="accept control requests over zenoh (default: refused)",
        )
        group.add_argument(
            "--scenario",
            type=Path,
            metavar="FILE",
            default=None,
            help="TOML timeline of control events at simulation times",
        )
        group.add_argument(
            "--no-telemetry",
            action="store_true",
            help="open no zenoh session (a --scenario still runs)",
        )

    def overrides(self, args: argparse.Namespace) -> dict[str, object]:
        """``telemetry.allow_control`` and ``telemetry.robot_name`` when given."""
        out: dict[str, object] = {}
        name = given_robot_name(args)
        if name is not None:
            out["telemetry.robot_name"] = name
        if args.allow_control:
            out["telemetry.allow_control"] = True
        return out

    def create(
        self, args: argparse.Namespace, config: Config, robots: tuple[RobotSetup, ...]
    ) -> TelemetryService | TeamTelemetry | None:
        """The service, or None when telemetry is off and there is no scenario."""
        params: TelemetryParams = config.build(TelemetryParams)
        robot_params = robots[0].robot
        check_state_rate(params, float(robot_params.controller.rate_hz))
        scenario = None
        if args.scenario is not None:
            try:
                scenario = load_scenario(args.scenario, type(robot_params.friction))
            except ScenarioError as exc:
                raise ConfigError(str(exc), origin=str(args.scenario)) from exc
        enabled = params.enabled and not args.no_telemetry
        if not enabled and scenario is None:
            return None
        spec = session_spec(args, params, daemon=True) if enabled else None
        if robots[0].name is not None:
            return team_service(robots, params, spec, scenario)
        if scenario is not None:
            scenario.check_robots([params.robot_name])
        return TelemetryService(params, spec, robot_params, scenario)


def team_service(
    robots: tuple[RobotSetup, ...],
    params: TelemetryParams,
    spec: SessionSpec | None,
    scenario: Scenario | None,
) -> TeamTelemetry:
    """A service per team robot (keys ``omnid/<name>/``), the scenario split by robot."""
    names = [str(r.name) for r in robots]
    if scenario is not None:
        try:
            scenario.check_robots(names)
        except ScenarioError as exc:
            raise ConfigError(str(exc), origin=scenario.source) from exc
    members = [
        TelemetryService(
            dataclasses.replace(params, robot_name=name),
            spec,
            robot.robot,
            None if scenario is None else scenario.for_robot(name),
            index=i,
        )
        for i, (name, robot) in enumerate(zip(names, robots, strict=True))
    ]
    return TeamTelemetry(members, spec)


PROVIDER: ServiceProvider = TelemetryProvider()  # mypy checks it against the seam
