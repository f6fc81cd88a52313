"""A :class:`~omnid.daemon.composition.DaemonSetup` from a loaded configuration: the team
expanded once, each robot's drive read by its profile (:data:`omnid.profiles.PROFILES`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from omnid.daemon.composition import DaemonSetup, RobotSetup, WorldSetup, check_channels
from omnid.daemon.params import BusParams, DaemonParams

if TYPE_CHECKING:
    from omnid.config import Config
    from omnid.profiles.base import AuxiliaryNodes


def robot_setup(config: Config, name: str | None = None) -> RobotSetup:
    """One robot's :class:`RobotSetup` from its configuration (``bus.channel`` its channel)."""
    from omnid.nodes import FirmwareParams
    from omnid.profiles import configured_drive

    return RobotSetup(
        name,
        str(config.value("bus.channel")),
        config.robot_params(),
        config.build(FirmwareParams),
        configured_drive(config),
        auxiliary=world_nodes(config),
        config=config,
    )


def world_nodes(config: Config) -> tuple[AuxiliaryNodes, ...]:
    """The robot's node groups of the world: on a field, the kicker board its drive profile
    builds (``DriveProfile.kicker``; a profile without one has none; docs/field.md)."""
    from omnid.physics.world_params import FieldParams
    from omnid.profiles import resolve

    if not config.build(FieldParams).enabled:
        return ()
    kicker = getattr(resolve(str(config.value("protocol.profile"))), "kicker", None)
    board = kicker(config) if kicker is not None else None
    return () if board is None else (board,)


def robot_setups(config: Config) -> tuple[RobotSetup, ...]:
    """The team's robots (``config.team``), or the single unnamed robot.

    Raises :class:`~omnid.config.ConfigError` for a bad robot key or two robots whose frame
    IDs collide on one channel.
    """
    from omnid.config import ConfigError
    from omnid.config.team import robot_configs

    if not config.team:
        return (robot_setup(config),)
    team = tuple(robot_setup(robot, name) for name, robot in robot_configs(config))
    try:
        check_channels(team)
    except ValueError as exc:
        raise ConfigError(f"[team]: {exc}", key="team.robots") from exc
    return team


def setup_from_config(config: Config, **extra: Any) -> DaemonSetup:
    """A :class:`DaemonSetup` from a loaded config (its ``[team]`` too); ``extra`` sets the
    other fields (``robots`` too: e.g. robots built once for the services)."""
    fields: dict[str, Any] = {
        "bus": config.build(BusParams),
        "daemon": config.build(DaemonParams),
        "config": config,
    }
    if "robots" not in extra:
        fields["robots"] = robot_setups(config)
    if "world" not in extra:
        fields["world"] = world_setup(config)
    return DaemonSetup(**{**fields, **extra})


def world_setup(config: Config) -> WorldSetup | None:
    """The daemon's world from the top-level ``field``, ``ball`` and ``kicker`` sections, or
    None with ``field.preset = "none"``."""
    from omnid.physics.world_params import BallParams, FieldParams, KickerParams

    field = config.build(FieldParams)
    if not field.enabled:
        return None
    return WorldSetup(field, config.build(BallParams), config.build(KickerParams))
