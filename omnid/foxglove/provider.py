"""Plugs the Foxglove bridge into ``omnid run``: ``--foxglove [HOST:PORT]``.

Importing this module needs no Foxglove package; ``create`` says how to install it when the
bridge is asked for and ``foxglove-sdk`` is missing.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from omnid.daemon.busio import BusSpec
from omnid.daemon.params import BusParams, parse_bus_args
from omnid.daemon.service import Service, ServiceProvider
from omnid.errors import OperationError
from omnid.foxglove.params import DEFAULT_LISTEN, FoxgloveParams
from omnid.telemetry.params import TelemetryParams

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.daemon.composition import RobotSetup
    from omnid.foxglove.bridge import BridgeRobot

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

    def overrides(self, args: argparse.Namespace) -> dict[str, object]:
        """``foxglove.listen`` when ``--foxglove`` is given."""
        return {} if args.foxglove is None else {"foxglove.listen": args.foxglove}

    def create(
        self, args: argparse.Namespace, config: Config, robots: tuple[RobotSetup, ...]
    ) -> Service | None:
        """The bridge, or None when ``foxglove.listen`` is empty."""
        params: FoxgloveParams = config.build(FoxgloveParams)
        if not params.listen:
            return None
        try:
            from omnid.foxglove.bridge import FoxgloveService
        except ImportError as exc:
            raise FoxgloveUnavailable(
                f"--foxglove needs the foxglove extra ({exc.name} is missing): {INSTALL_HINT}"
            ) from None
        extra = parse_bus_args(getattr(args, "bus_arg", []), "--bus-arg")
        single = config.build(TelemetryParams).robot_name  # the unnamed robot's topic name
        members = [
            _bridge_robot(robot.name or single, config, robot, i, extra)
            for i, robot in enumerate(robots)
        ]
        return FoxgloveService(params, members)


def _bridge_robot(
    name: str, config: Config, robot: RobotSetup, index: int, extra: dict[str, object]
) -> BridgeRobot:
    """One robot of the bridge: its bus (for the raw frames) and its decoding protocol (None
    for a profile whose frames are served raw, not misread by a DBC)."""
    from omnid.foxglove.bridge import BridgeRobot

    bus: BusParams = config.build(BusParams)
    spec = BusSpec(bus.interface, robot.channel, {**bus.kwargs, **extra})
    return BridgeRobot(name, robot.robot, index, spec, robot.drive.frame_decoder())


PROVIDER: ServiceProvider = FoxgloveProvider()  # mypy checks it against the seam
