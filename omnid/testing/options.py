"""What a test asks of an emulator: :class:`EmulatorOptions` (the ``omnid_emulator`` factory's
keyword arguments), their checks and the configuration they load."""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omnid.errors import OperationError
from omnid.profiles import PROFILES

if TYPE_CHECKING:
    from omnid.config import Config

_channel_ids = itertools.count()


def unique_channel() -> str:
    """A virtual channel name no other emulator of this process (or another) uses.

    At most 16 characters: socketcand refuses longer channel names.
    """
    return f"hil-{os.getpid()}-{next(_channel_ids)}"


class EmulatorError(OperationError, RuntimeError):
    """The emulator cannot start, stopped unexpectedly, or did not answer in time."""


@dataclass(frozen=True)
class EmulatorOptions:
    """How to start an emulator (the keyword arguments of the ``omnid_emulator`` factory)."""

    preset: str = "paper"
    profile: str = "dbc"  #: a row of omnid.profiles.PROFILES: "dbc", "cia402" (CANopen drives)
    interface: str = "virtual"
    channel: str | None = None  #: None: a unique virtual channel (required for other buses)
    lockstep: bool = True
    sets: tuple[str, ...] = ()  #: ``section.key=VALUE`` (TOML), applied after ``config``
    config: Path | None = None  #: a TOML config file
    process: bool = False  #: run ``omnid run`` as a child process
    bus_args: dict[str, Any] = field(default_factory=dict)  #: extra ``can.Bus`` arguments
    robot: str = "robot1"
    #: a team (docs/team.md): ``NAME`` (in-process: a fresh virtual channel, or its [team]
    #: table's) or ``NAME=CHANNEL[@ID_OFFSET]`` items; ``robot=`` of the calls below picks one
    team: tuple[str, ...] = ()
    start_timeout_s: float = 60.0  #: wall time to boot (the physics kernel may compile)
    wait_timeout_s: float = 30.0  #: wall time bound of any single wait for the daemon

    def check(self) -> None:
        """Refuse what cannot work, with the fix."""
        if self.profile not in PROFILES:
            raise EmulatorError(
                f"profile {self.profile!r}: not available; one of {', '.join(PROFILES)} "
                "(dbc: omnid.dbc or your DBC; cia402: CANopen CiA 402 drives)"
            )
        bare = [item for item in self.team if "=" not in item]
        if bare and (self.interface != "virtual" or self.process):
            raise EmulatorError(
                f"team robot {bare[0]!r}: on interface {self.interface!r} or in a child "
                "process give each robot its channel, NAME=CHANNEL[@ID_OFFSET]"
            )
        if self.interface != "virtual" and not self.channel and not self.team:
            raise EmulatorError(
                f"interface {self.interface!r} needs a channel (--omnid-channel vcan0)"
            )

    def config_sets(self, channel: str) -> list[str]:
        """The ``--set`` items that put the daemon on this bus and mode, then the test's own."""
        return [
            f"bus.interface={json.dumps(self.interface)}",
            f"bus.channel={json.dumps(channel)}",
            f"daemon.lockstep={'true' if self.lockstep else 'false'}",
            f"protocol.profile={json.dumps(self.profile)}",
            f"telemetry.robot_name={json.dumps(self.robot)}",
            "telemetry.allow_control=true",
            "telemetry.event_history=100000",
            *self.sets,
        ]

    def load(self) -> Config:
        """The merged configuration (environment variables are ignored: tests repeat) on
        :attr:`channel` or a fresh virtual one, with :attr:`team` over its ``[team]``: a bare
        NAME takes its table's channel or a fresh virtual one; ``team``'s robots come first, in its
        order, then the other ``[team]`` robots."""
        from omnid.config import load_config
        from omnid.config.team import TeamEntry, check_robot_name, merge_entries, parse_robot_option

        config = load_config(
            preset=self.preset,
            files=[self.config] if self.config else [],
            env={},
            sets=self.config_sets(self.channel or unique_channel()),
        )
        if not self.team:
            return config
        tables = {e.name: e for e in config.team}
        entries = []
        for item in self.team:
            if "=" in item:
                entries.append(parse_robot_option(item))
                continue
            name = check_robot_name(item, "omnid_emulator(team=...)")
            table = tables.get(name)
            ch = table.channel if table is not None and table.channel else unique_channel()
            entries.append(TeamEntry(name, ch, {}, "omnid_emulator"))
        merged = {e.name: e for e in merge_entries(config.team, entries)}
        # the robots of ``team`` first, in its order: the first of them is the emulator's own
        named = [merged.pop(e.name) for e in entries]
        return config.with_team((*named, *merged.values()))
