"""The ``[team]`` section and ``omnid run --robot NAME=CHANNEL[@ID_OFFSET]``: robots of one daemon.

    [team.robots.a]                 # one table per robot, in daemon order
    channel = "vcan0"               # its bus channel (default: bus.channel)
    id_offset = 0                   # shorthand for protocol.id_offset
    [team.robots.b]
    channel = "vcan0"
    id_offset = 0x20
    robot.mass_kg = 6.0             # any per-robot key as section.key: physics, controller,
    friction.mu_max = 0.3           # protocol and cia402
    cia402.node_ids = [4, 5, 6]

Each robot's values are the top-level configuration with its keys laid over it
(:meth:`omnid.config.Config.override`, so the usual checks and messages apply). Pure: no I/O.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from omnid.config.errors import ConfigError
from omnid.config.values import format_value

if TYPE_CHECKING:
    from omnid.config.loader import Config

#: a robot name is one zenoh key chunk of these characters (``omnid/<name>/state``)
ROBOT_NAME = re.compile(r"[a-z0-9_-]+")
#: sections one robot may override; the others (bus, daemon, telemetry, ...) are daemon-wide
DAEMON_WIDE = frozenset(("bus", "daemon", "telemetry", "socketcand", "foxglove"))
_ROBOT_KEYS = ("channel", "id_offset")


@dataclass(frozen=True)
class TeamEntry:
    """One robot of the team: its name, channel (None: ``bus.channel``) and overrides."""

    name: str
    channel: str | None = None
    #: ``section.key`` -> value laid over the top-level configuration
    overrides: Mapping[str, Any] = field(default_factory=dict)
    origin: str = "[team]"

    @property
    def source(self) -> str:
        """The source tag of its keys, e.g. ``team.robots.b`` (named in error messages)."""
        return f"team.robots.{self.name}"


def check_robot_name(name: object, where: str) -> str:
    """``name`` if it is a usable robot name; ConfigError naming ``where`` otherwise."""
    if not isinstance(name, str) or not ROBOT_NAME.fullmatch(name):
        raise ConfigError(
            f"{where}: robot name {format_value(name)}: lower-case letters, digits, _ and - "
            "(one zenoh key chunk, e.g. a, robot-2)",
            origin=where,
            key="team.robots",
            value=name,
            allowed="[a-z0-9_-]+",
        )
    return name


def _finite(value: Any, where: str) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where} = {value}: a finite number", origin=where, value=value)
    if isinstance(value, list):
        for item in value:
            _finite(item, where)
    return value


def _id_offset(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(
            f"{where} = {format_value(value)}: an integer >= 0 (added to every frame ID)",
            origin=where,
            value=value,
        )
    return value


def _entry(name: str, table: Any, origin: str) -> TeamEntry:
    where = f"{origin}: team.robots.{name}"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table [team.robots.{name}]", origin=origin)
    channel: str | None = None
    overrides: dict[str, Any] = {}
    for key, value in table.items():
        if key == "channel":
            if not isinstance(value, str) or not value.strip():
                raise ConfigError(f"{where}.channel = {format_value(value)}: a channel name")
            channel = value
        elif key == "id_offset":
            overrides["protocol.id_offset"] = _id_offset(value, f"{where}.id_offset")
        elif isinstance(value, dict):
            if key in DAEMON_WIDE:
                raise ConfigError(
                    f"{where}.{key}: [{key}] is daemon-wide; set it at the top level",
                    origin=origin,
                    key=f"team.robots.{name}.{key}",
                )
            for sub, item in value.items():
                overrides[f"{key}.{sub}"] = _finite(item, f"{where}.{key}.{sub}")
        else:
            raise ConfigError(
                f"{where}: unknown key {key!r}; a robot takes {', '.join(_ROBOT_KEYS)} and "
                "section.key overrides (e.g. robot.mass_kg = 6.0)",
                origin=origin,
                key=f"team.robots.{name}.{key}",
            )
    return TeamEntry(name, channel, overrides, origin)


def parse_team_table(table: Any, origin: str) -> dict[str, TeamEntry]:
    """The robots of one file's ``[team]`` table, by name, in file order."""
    if not isinstance(table, dict):
        raise ConfigError(f"{origin}: team = {format_value(table)}: expected a [team] table")
    for key in table:
        if key != "robots":
            raise ConfigError(
                f"{origin}: unknown key team.{key}; [team] holds [team.robots.NAME] tables",
                origin=origin,
                key=f"team.{key}",
            )
    robots = table.get("robots", {})
    if not isinstance(robots, dict):
        raise ConfigError(f"{origin}: team.robots: expected [team.robots.NAME] tables")
    return {
        check_robot_name(name, origin): _entry(name, value, origin)
        for name, value in robots.items()
    }


def parse_robot_option(text: str) -> TeamEntry:
    """``"b=vcan1@0x20"`` -> robot b on vcan1 with ``protocol.id_offset`` 0x20."""
    where = f"--robot {text}"
    name, sep, rest = text.partition("=")
    channel, at, offset = rest.partition("@")
    if not sep or not channel.strip():
        raise ConfigError(
            f"{where}: expected NAME=CHANNEL[@ID_OFFSET], e.g. a=vcan0 or b=vcan0@0x20"
        )
    overrides: dict[str, Any] = {}
    if at:
        try:
            value = int(offset.strip(), 0)
        except ValueError:
            value = -1
        overrides["protocol.id_offset"] = _id_offset(value if value >= 0 else offset, where)
    return TeamEntry(check_robot_name(name.strip(), where), channel.strip(), overrides, "--robot")


def merge_entries(base: Sequence[TeamEntry], options: Sequence[TeamEntry]) -> tuple[TeamEntry, ...]:
    """``--robot`` options over the ``[team]`` robots: a known name gets the option's channel
    and offset on top of its table, a new name is appended; a name twice in ``options`` is an
    error."""
    out = {e.name: e for e in base}
    seen: set[str] = set()
    for opt in options:
        if opt.name in seen:
            raise ConfigError(f"--robot {opt.name}: given twice", key="--robot", value=opt.name)
        seen.add(opt.name)
        old = out.get(opt.name)
        if old is not None:
            opt = TeamEntry(opt.name, opt.channel, {**old.overrides, **opt.overrides}, old.origin)
        out[opt.name] = opt
    return tuple(out.values())


def robot_configs(config: Config) -> list[tuple[str, Config]]:
    """Each team robot's name and its configuration (top level with its keys over it).

    Raises ConfigError naming ``team.robots.NAME`` for an unknown key or a bad value, and when
    a robot's ``controller.rate_hz`` differs from the first's (one clock for the team).
    """
    out: list[tuple[str, Config]] = []
    for entry in config.team:
        values = dict(entry.overrides)
        if entry.channel is not None:
            values["bus.channel"] = entry.channel
        robot = config.override(values, entry.source) if values else config
        out.append((entry.name, robot))
    if out:
        first_name, first = out[0]
        rate = first.value("controller.rate_hz")
        for name, robot in out[1:]:
            if robot.value("controller.rate_hz") != rate:
                raise ConfigError(
                    f"team.robots.{name}: controller.rate_hz = "
                    f"{format_value(robot.value('controller.rate_hz'))}: equal to robot "
                    f"{first_name}'s ({format_value(rate)}): one clock for the team",
                    key=f"team.robots.{name}.controller.rate_hz",
                )
    return out
