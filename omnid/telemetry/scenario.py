"""Scenario files: a TOML timeline of control requests at simulation times.

    name = "carpet change"          # optional
    [[event]]
    t_s = 1.0                       # simulation time, s
    control = "friction"            # friction | load | pose | fault
    mu_max = 0.4                    # the request's keys, as for `omnid control`
    robot = "b"                     # optional: only this robot of a team (default: every one)

The whole file is checked before the daemon starts; errors name the file, the event and the
key. Events apply at the first controller tick whose time reaches ``t_s`` (in lockstep that
is exact and repeatable).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omnid.errors import ConfigurationError
from omnid.telemetry.requests import ControlError, ControlRequest, parse_request

#: float tolerance when comparing event times with tick times (well below any period)
TIME_TOLERANCE_S = 1e-7
_TOP_KEYS = ("name", "description", "event")


class ScenarioError(ConfigurationError):
    """A scenario file cannot be used; the message names the file, event and key."""


@dataclass(frozen=True)
class ScenarioEvent:
    """One timeline entry: a checked request due at ``t_s``."""

    t_s: float
    request: ControlRequest
    number: int  # 1-based position in the file, for messages
    robot: str | None = None  #: the team robot it addresses; None: every robot


@dataclass(frozen=True)
class Scenario:
    """A checked timeline, sorted by time (file order among equal times)."""

    name: str
    events: tuple[ScenarioEvent, ...]
    source: str = "<text>"

    def check_robots(self, names: Sequence[str]) -> None:
        """Raise :class:`ScenarioError` when an event names a robot not in ``names``."""
        for event in self.events:
            if event.robot is not None and event.robot not in names:
                raise ScenarioError(
                    f"{self.source}: event {event.number}: robot = {event.robot!r}: one of "
                    f"{', '.join(names)}"
                )

    def for_robot(self, name: str) -> Scenario:
        """The events robot ``name`` applies: its own and those naming no robot."""
        mine = tuple(e for e in self.events if e.robot in (None, name))
        return Scenario(self.name, mine, self.source)


def parse_scenario(text: str, source: str = "<text>", friction_cls: type | None = None) -> Scenario:
    """Parse and check scenario TOML ``text``; raises :class:`ScenarioError`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from exc
    for key in data:
        if key not in _TOP_KEYS:
            raise ScenarioError(
                f"{source}: unknown top-level key {key!r}; allowed: {', '.join(_TOP_KEYS)}"
            )
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ScenarioError(f"{source}: name = {name!r}: a string")
    entries = data.get("event", [])
    if not isinstance(entries, list):
        raise ScenarioError(f"{source}: event must be an array of tables ([[event]])")
    events = [_parse_event(entry, n, source, friction_cls) for n, entry in enumerate(entries, 1)]
    events.sort(key=lambda e: (e.t_s, e.number))
    return Scenario(name, tuple(events), source)


def load_scenario(path: Path, friction_cls: type | None = None) -> Scenario:
    """Read and check a scenario file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    return parse_scenario(text, str(path), friction_cls)


def _parse_event(entry: Any, number: int, source: str, friction_cls: type | None) -> ScenarioEvent:
    where = f"{source}: event {number}"
    if not isinstance(entry, Mapping):
        raise ScenarioError(f"{where}: must be a table")
    t_s = entry.get("t_s")
    if isinstance(t_s, bool) or not isinstance(t_s, (int, float)) or not math.isfinite(t_s):
        raise ScenarioError(f"{where}: t_s = {t_s!r}: a finite number of seconds >= 0")
    if t_s < 0:
        raise ScenarioError(f"{where}: t_s = {t_s!r}: a finite number of seconds >= 0")
    control = entry.get("control")
    if not isinstance(control, str):
        raise ScenarioError(f"{where} (t_s = {t_s:g}): control = {control!r}: a request name")
    robot = entry.get("robot")
    if robot is not None and not isinstance(robot, str):
        raise ScenarioError(f"{where} (t_s = {t_s:g}): robot = {robot!r}: a robot name")
    payload = {k: v for k, v in entry.items() if k not in ("t_s", "control", "robot")}
    try:
        request = parse_request(control, payload, friction_cls)
    except ControlError as exc:
        raise ScenarioError(f"{where} (t_s = {t_s:g}): {exc}") from exc
    return ScenarioEvent(float(t_s), request, number, robot)


class ScenarioCursor:
    """Hands out the events that have come due, each exactly once."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._next = 0

    @property
    def remaining(self) -> int:
        """Events not yet due."""
        return len(self.scenario.events) - self._next

    def due(self, t_s: float) -> list[ScenarioEvent]:
        """Events with ``t_s`` at or before ``t_s`` (within :data:`TIME_TOLERANCE_S`)."""
        events = self.scenario.events
        start = self._next
        while self._next < len(events) and events[self._next].t_s <= t_s + TIME_TOLERANCE_S:
            self._next += 1
        return list(events[start : self._next])
