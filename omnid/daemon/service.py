"""The service seam: what a service plugged into the daemon sees, and how ``omnid run`` finds it.

A :class:`Service` is started once the bus is attached and closed, in reverse order, at
shutdown. ``after_tick`` runs on the control loop after every advance of time: it must be cheap
and must never block (hand heavy work to a thread or a bounded queue). A provider module listed
in :data:`omnid.registry.PROVIDER_MODULES` adds a service's options to ``omnid run`` and builds it.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from omnid.daemon.events import EventSink
from omnid.daemon.faults import FaultKnobs
from omnid.errors import OperationError

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.daemon.composition import RobotSetup
    from omnid.nodes.drive_bank import DriveBank, NodeGroup
    from omnid.physics import Robots
    from omnid.physics.sensors import Sensors
    from omnid.physics.world import World

log = logging.getLogger(__name__)


class ServiceStartError(OperationError, RuntimeError):
    """A service cannot start (e.g. its port is taken): ``omnid run`` prints it and exits 1."""


@dataclass(frozen=True)
class RobotHandle:
    """One robot of the daemon as services see it: batch row ``index`` of ``robots``."""

    name: str | None  #: its team name; None for the single unnamed robot
    index: int
    bank: DriveBank
    events: EventSink  #: this robot's node events only (the daemon's sink has every event)
    channel: str
    auxiliary: tuple[NodeGroup, ...] = ()  #: its node groups beside the drive


@dataclass
class ServiceContext:
    """What a service may use. ``robots`` (the physics batch) and each member's bank are live:
    read them in ``after_tick``."""

    loop: asyncio.AbstractEventLoop
    config: Config | None  #: the loaded config, None when the setup was built directly
    robots: Robots
    events: EventSink  #: every event (nodes of every robot, and the daemon's)
    faults: FaultKnobs
    counters: Callable[[], dict[str, float]]  #: snapshot of the daemon's counters
    lockstep: bool
    members: tuple[RobotHandle, ...]  #: every robot, in batch order (one for a single robot)
    world: World | None = None  #: the field, ball and contacts; None: robots in empty space
    #: on a field, each robot's vision and self-localisation (stepped by the daemon)
    sensors: tuple[Sensors, ...] = ()

    def robot(self, index: int) -> RobotHandle:
        """Robot ``index`` of the batch."""
        return self.members[index]


@runtime_checkable
class CountingService(Protocol):
    """A service with counters of its own: the daemon's counters include them as
    ``<name>.<counter>`` (the exit log line, ``omnid query counters``, the plugin's counters)."""

    name: str

    def service_counters(self) -> dict[str, int]:
        """A snapshot of the service's counters (cheap; called from the daemon's loop)."""
        ...


@runtime_checkable
class Service(Protocol):
    """A component plugged into the daemon (see module doc)."""

    name: str

    async def start(self, ctx: ServiceContext) -> None:
        """Open resources; called once after the bus is attached."""

    def after_tick(self, t_s: float) -> None:
        """Called after each advance of simulation time to ``t_s``; cheap, non-blocking."""

    async def close(self) -> None:
        """Release resources; bounded by the daemon's shutdown timeout."""


class ServiceProvider(Protocol):
    """Adds a service's options to ``omnid run`` and builds the service from the config.

    A provider module listed in :data:`omnid.registry.PROVIDER_MODULES` exposes one as
    ``PROVIDER``. An option that stands for a config key is returned by :meth:`overrides`, and
    ``omnid run`` lays it over the configuration (source "command line") before anything is
    built, so the merged configuration says where every value came from.
    """

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add options to the ``omnid run`` parser; every option gets a default."""

    def overrides(self, args: argparse.Namespace) -> dict[str, object]:
        """The config keys the given options set (``{"socketcand.listen": ...}``)."""
        ...

    def create(
        self, args: argparse.Namespace, config: Config, robots: tuple[RobotSetup, ...]
    ) -> Service | None:
        """The service for this config and these robots, or None when it is switched off.

        May raise ``ParameterError`` or ``omnid.config.ConfigError`` (exit code 2).
        """


def load_providers(modules: tuple[str, ...] | None = None) -> list[ServiceProvider]:
    """Import the provider modules that exist (:data:`omnid.registry.PROVIDER_MODULES` by
    default; an error inside one propagates)."""
    from omnid.registry import PROVIDER_MODULES

    out: list[ServiceProvider] = []
    for name in PROVIDER_MODULES if modules is None else modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            log.debug("service provider %s not installed", name)
            continue
        provider: ServiceProvider = module.PROVIDER
        out.append(provider)
    return out


def provider_service(
    provider: ServiceProvider, args: argparse.Namespace, config: Config
) -> Service | None:
    """``provider``'s service as ``omnid run`` builds it: its options laid over ``config``
    (source "command line"), then created for the configuration's robots."""
    from omnid.daemon.from_config import robot_setups

    overrides = provider.overrides(args)
    if overrides:
        config = config.override(overrides, "command line")
    return provider.create(args, config, robot_setups(config))
