"""Plugs the socketcand server into ``omnid run``: ``--socketcand HOST[:PORT]``."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from omnid.daemon.busio import BusSpec
from omnid.daemon.params import BusParams, parse_bus_args
from omnid.socketcand.params import DEFAULT_PORT, SocketcandParams
from omnid.socketcand.service import SocketcandService

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.daemon.composition import RobotSetup


class SocketcandProvider:
    """The :class:`~omnid.daemon.service.ServiceProvider` of the socketcand server."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add ``--socketcand`` to the ``omnid run`` parser."""
        group = parser.add_argument_group("socketcand (CAN over TCP)")
        group.add_argument(
            "--socketcand",
            metavar="HOST[:PORT]",
            default=None,
            help=f"serve the bus over the socketcand protocol (port {DEFAULT_PORT} by default); "
            "loopback unless another address is given; no authentication",
        )

    def overrides(self, args: argparse.Namespace) -> dict[str, object]:
        """``socketcand.listen`` when ``--socketcand`` is given."""
        return {} if args.socketcand is None else {"socketcand.listen": args.socketcand}

    def create(
        self, args: argparse.Namespace, config: Config, robots: tuple[RobotSetup, ...]
    ) -> SocketcandService | None:
        """The service for the robots' buses (each distinct channel a bus by name), or None
        when ``socketcand.listen`` is empty."""
        params: SocketcandParams = config.build(SocketcandParams)
        if not params.listen:
            return None
        bus: BusParams = config.build(BusParams)
        extra = parse_bus_args(getattr(args, "bus_arg", []), "--bus-arg")
        channels = list(dict.fromkeys(r.channel for r in robots))
        specs = [BusSpec(bus.interface, ch, {**bus.kwargs, **extra}) for ch in channels]
        return SocketcandService(params, specs[0], specs[1:])


PROVIDER = SocketcandProvider()
