"""Plugs the Foxglove bridge into ``omnid run``: ``--foxglove [HOST:PORT]``.

Importing this module needs no Foxglove package; ``create`` says how to install it when the
bridge is asked for and ``foxglove-sdk`` is missing.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import TYPE_CHECKING

from omnid.config.team import robot_configs
from omnid.daemon.busio import BusSpec
from omnid.daemon.params import BusParams, parse_bus_args
from omnid.daemon.service import Service, ServiceProvider
from omnid.errors import OperationError
from omnid.foxglove.params import DEFAULT_LISTEN, FoxgloveParams
from omnid.protocol import ProtocolParams, load_protocol
from omnid.telemetry.client import robot_name
from omnid.telemetry.params import TelemetryParams

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.foxglove.bridge import BridgeRobot
    from omnid.physics import RobotParams

INSTALL_HINT = "pip install 'omnid[foxglove]'"


class FoxgloveUnavailable(OperationError, RuntimeError):
    """The ``foxglove`` extra (foxglove-sdk) is not installed: exit 1 with the fix."""


class FoxgloveProvider:
    """The :class:`~omnid.daemon.service.ServiceProvider` of the Foxglove bridge."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add ``--foxglove`` to the ``omnid run`` parser."""
        group = parser.add_argument_group("Foxglove (live view)")
        group.add_argument(
            "--foxglove",
            nargs="?",
            const=DEFAULT_LISTEN,
            default=None,
            metavar="HOST:PORT",
            help=f"serve a Foxglove WebSocket (default {DEFAULT_LISTEN} when given without a "
            "value); loopback unless another address is given; no authentication",
        )

    def create(
        self, args: argparse.Namespace, config: Config, robot_params: RobotParams
    ) -> Service | None:
        """The bridge, or None when ``foxglove.listen`` is empty and ``--foxglove`` not given."""
        params: FoxgloveParams = config.build(FoxgloveParams)
        if args.foxglove is not None:
            params = dataclasses.replace(params, listen=args.foxglove)
            params.validate()
        if not params.listen:
            return None
        try:
            from omnid.foxglove.bridge import FoxgloveService
        except ImportError as exc:
            raise FoxgloveUnavailable(
                f"--foxglove needs the foxglove extra ({exc.name} is missing): {INSTALL_HINT}"
            ) from None
        extra = parse_bus_args(getattr(args, "bus_arg", []), "--bus-arg")
        if config.team:  # every team robot in the one server, under its name
            members = [
                _bridge_robot(name, robot, robot.robot_params(), i, extra)
                for i, (name, robot) in enumerate(robot_configs(config))
            ]
        else:
            name = robot_name(args, config.build(TelemetryParams))
            members = [_bridge_robot(name, config, robot_params, 0, extra)]
        return FoxgloveService(params, members)


def _bridge_robot(
    name: str, config: Config, robot_params: RobotParams, index: int, extra: dict[str, object]
) -> BridgeRobot:
    """One robot of the bridge: its bus (for the raw frames) and its decoding protocol."""
    from omnid.foxglove.bridge import BridgeRobot

    bus: BusParams = config.build(BusParams)
    spec = BusSpec(bus.interface, bus.channel, {**bus.kwargs, **extra})
    proto_params: ProtocolParams = config.build(ProtocolParams)
    # frames of another profile (CANopen CiA 402) are served raw, not misread by the DBC
    protocol = load_protocol(proto_params) if proto_params.profile == "dbc" else None
    return BridgeRobot(name, robot_params, index, spec, protocol)


PROVIDER: ServiceProvider = FoxgloveProvider()  # mypy checks it against the seam
