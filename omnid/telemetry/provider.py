"""Plugs telemetry into ``omnid run``: its options, and the service built from them.

Options: ``--allow-control``, ``--scenario FILE``, ``--robot NAME``, ``--no-telemetry``,
``--zenoh-config FILE``, ``--zenoh-listen``, ``--zenoh-connect``. Each has a default, so
:meth:`TelemetryProvider.create` reads them from the namespace directly.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omnid.config import Config, ConfigError
from omnid.config.team import robot_configs
from omnid.daemon.service import ServiceProvider
from omnid.telemetry.client import add_zenoh_args, robot_name, session_spec
from omnid.telemetry.params import TelemetryParams
from omnid.telemetry.scenario import Scenario, ScenarioError, load_scenario
from omnid.telemetry.service import TelemetryService, check_state_rate
from omnid.telemetry.session import SessionSpec
from omnid.telemetry.team import TeamTelemetry

if TYPE_CHECKING:
    from omnid.physics import RobotParams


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

    def create(
        self, args: argparse.Namespace, config: Config, robot_params: RobotParams
    ) -> TelemetryService | TeamTelemetry | None:
        """The service, or None when telemetry is off and there is no scenario."""
        params: TelemetryParams = config.build(TelemetryParams)
        changes: dict[str, Any] = {"robot_name": robot_name(args, params)}
        if args.allow_control:
            changes["allow_control"] = True
        params = dataclasses.replace(params, **changes)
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
        if config.team:
            return team_service(config, params, spec, scenario)
        if scenario is not None:
            scenario.check_robots([params.robot_name])
        return TelemetryService(params, spec, robot_params, scenario)


def team_service(
    config: Config, params: TelemetryParams, spec: SessionSpec | None, scenario: Scenario | None
) -> TeamTelemetry:
    """A service per team robot (keys ``omnid/<name>/``), the scenario split by robot."""
    robots = robot_configs(config)
    if scenario is not None:
        try:
            scenario.check_robots([name for name, _ in robots])
        except ScenarioError as exc:
            raise ConfigError(str(exc), origin=scenario.source) from exc
    members = [
        TelemetryService(
            dataclasses.replace(params, robot_name=name),
            spec,
            robot.robot_params(),
            None if scenario is None else scenario.for_robot(name),
            index=i,
        )
        for i, (name, robot) in enumerate(robots)
    ]
    return TeamTelemetry(members, spec)


PROVIDER: ServiceProvider = TelemetryProvider()  # mypy checks it against the seam
