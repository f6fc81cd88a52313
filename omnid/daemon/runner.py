"""Running the daemon as a process: event loop, signals, exit codes.

SIGINT and SIGTERM only set the stop event; the daemon then winds down within its shutdown
timeout. A second SIGINT forces an immediate exit (code 130).
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import sys
from typing import TYPE_CHECKING, Any

from omnid.daemon.clock import new_event_loop
from omnid.daemon.core import Daemon, DaemonSetup
from omnid.daemon.params import BusParams, DaemonParams
from omnid.daemon.profile import RobotSetup, check_channels

if TYPE_CHECKING:
    from omnid.config import Config

log = logging.getLogger("omnid.daemon")

EXIT_FORCED = 130


def _install_signals(loop: asyncio.AbstractEventLoop, stop: asyncio.Event) -> list[int]:
    def on_signal(signum: int) -> None:
        if stop.is_set() and signum == signal.SIGINT:
            print("omnid: second interrupt, forced exit", file=sys.stderr, flush=True)
            os._exit(EXIT_FORCED)
        log.info("%s received, shutting down", signal.Signals(signum).name)
        stop.set()

    installed: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, on_signal, sig)
            installed.append(sig)
        except (NotImplementedError, RuntimeError, ValueError):  # not the main thread
            log.debug("cannot install a handler for %s", sig)
    return installed


def run_daemon(
    setup: DaemonSetup, stop: asyncio.Event | None = None, install_signals: bool = True
) -> int:
    """Run the daemon on a new (precise) event loop until a signal or ``stop``; returns 0.

    Raises :class:`~omnid.daemon.busio.BusAttachError` or
    :class:`~omnid.daemon.service.ServiceStartError` (``OperationError``s: the CLI prints them as
    ``omnid run: error: ...`` and exits 1).
    """
    loop = new_event_loop(setup.daemon.precise_timer)
    installed: list[int] = []
    try:
        asyncio.set_event_loop(loop)
        stop = stop if stop is not None else asyncio.Event()
        if install_signals:
            installed = _install_signals(loop, stop)
        daemon = Daemon(setup)
        loop.run_until_complete(daemon.run(stop))
        return 0
    finally:
        for sig in installed:
            loop.remove_signal_handler(sig)
        loop.run_until_complete(loop.shutdown_asyncgens())
        loop.run_until_complete(loop.shutdown_default_executor())
        asyncio.set_event_loop(None)
        loop.close()


def robot_setup(config: Config, name: str | None = None) -> RobotSetup:
    """One robot's :class:`RobotSetup` from its configuration (``bus.channel`` its channel)."""
    from omnid.nodes import FirmwareParams
    from omnid.protocol import ProtocolParams, load_protocol

    params = config.build(ProtocolParams)
    protocol_name = params.dbc or "omnid.dbc"
    cia402 = None
    if params.profile == "cia402":
        from omnid.nodes.cia402 import Cia402Params

        cia402, protocol_name = config.build(Cia402Params), "cia402.eds"
    return RobotSetup(
        name,
        str(config.value("bus.channel")),
        config.robot_params(),
        config.build(FirmwareParams),
        load_protocol(params),
        protocol_name,
        params.profile,
        cia402,
    )


def team_setups(config: Config) -> tuple[RobotSetup, ...]:
    """The team's robots (``config.team``; empty for a single robot).

    Raises :class:`~omnid.config.ConfigError` for a bad robot key or two robots whose frame
    IDs collide on one channel.
    """
    from omnid.config import ConfigError
    from omnid.config.team import robot_configs

    team = tuple(robot_setup(robot, name) for name, robot in robot_configs(config))
    try:
        check_channels(team)
    except ValueError as exc:
        raise ConfigError(f"[team]: {exc}", key="team.robots") from exc
    return team


def setup_from_config(config: Config, **extra: Any) -> DaemonSetup:
    """A :class:`DaemonSetup` from a loaded config (its ``[team]`` too); ``extra`` sets the
    other fields."""
    single = robot_setup(config)
    fields: dict[str, Any] = {
        "bus": config.build(BusParams),
        "daemon": config.build(DaemonParams),
        "robot": single.robot,
        "firmware": single.firmware,
        "protocol": single.protocol,
        "protocol_name": single.protocol_name,
        "config": config,
        "profile": single.profile,
        "cia402": single.cia402,
        "team": team_setups(config),
    }
    return DaemonSetup(**{**fields, **extra})
