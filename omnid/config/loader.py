"""Layered configuration: defaults < preset < TOML files < ``OMNID_*`` environment < ``--set``.

Every value remembers its source (``default``, ``preset:NAME``, ``file:/path``,
``env:OMNID_SECTION__KEY``, ``--set``). Validation happens once, here: each registered
dataclass is built and its ``validate()`` called; errors become :class:`ConfigError`
naming the origin, the key, the value and what is allowed.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from omnid.config.errors import ConfigError, describe_origin
from omnid.config.schema_index import SchemaIndex
from omnid.config.team import TeamEntry, parse_team_table
from omnid.config.validate import build_all
from omnid.config.values import coerce, format_value, parse_value
from omnid.schema import allowed_text

if TYPE_CHECKING:
    from omnid.physics import RobotParams

_T = TypeVar("_T")

ENV_PREFIX = "OMNID_"
ENV_SEPARATOR = "__"
DEFAULT_PRESET = "paper"
#: Folder of the shipped presets (``omnid/presets/<name>.toml``); tests point it elsewhere.
PRESET_DIR: Traversable = resources.files("omnid") / "presets"


def schema_index() -> SchemaIndex:
    """Index of the sections registered in :mod:`omnid.registry`."""
    from omnid.registry import config_sections

    return SchemaIndex(list(config_sections()))


def available_presets() -> list[str]:
    """Names of the presets shipped in ``omnid/presets``."""
    if not PRESET_DIR.is_dir():
        return []
    return sorted(p.name[:-5] for p in PRESET_DIR.iterdir() if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    """The TOML text of preset ``name``; ConfigError listing the presets when it does not exist."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ConfigError(f"--preset {name!r}: not a preset name", key="preset", value=name)
    resource = PRESET_DIR / f"{name}.toml"
    if not resource.is_file():
        known = ", ".join(available_presets()) or "none installed"
        raise ConfigError(
            f"--preset {name!r}: unknown preset; available: {known}",
            key="preset",
            value=name,
            allowed=known,
        )
    return resource.read_text(encoding="utf-8")


class _Layers:
    """Merged values and their sources while loading."""

    def __init__(self, index: SchemaIndex) -> None:
        self.index = index
        self.values: dict[str, Any] = {k: info.default for k, info in index.keys.items()}
        self.sources: dict[str, str] = dict.fromkeys(index.keys, "default")
        self.team: dict[str, TeamEntry] = {}  #: [team] robots; a later file's table wins

    def put(self, key: str, value: Any, source: str) -> None:
        self.values[key] = coerce(value, self.index.keys[key].default)
        self.sources[key] = source

    def apply_toml(self, text: str, source: str) -> None:
        origin = describe_origin(source)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{origin}: invalid TOML: {exc}", origin=origin) from None
        for section, table in data.items():
            if section == "team":
                self.team.update(parse_team_table(table, origin))
                continue
            if section not in self.index.sections:
                raise ConfigError(
                    f"{origin}: unknown section [{section}]{self.index.suggest_section(section)}",
                    origin=origin,
                    key=section,
                )
            if not isinstance(table, dict):
                raise ConfigError(
                    f"{origin}: {section} = {format_value(table)}: expected a [{section}] table",
                    origin=origin,
                    key=section,
                    value=table,
                )
            for name, value in table.items():
                self._check_key(section, name, origin)
                self.put(f"{section}.{name}", value, source)

    def _check_key(self, section: str, name: str, origin: str) -> None:
        if f"{section}.{name}" not in self.index.keys:
            raise ConfigError(
                f"{origin}: unknown key {section}.{name}{self.index.suggest_key(section, name)}",
                origin=origin,
                key=f"{section}.{name}",
            )

    def apply_text(self, key: str, text: str, source: str, origin: str) -> None:
        """Apply one ``key = text`` (text in TOML syntax) from --set or the environment."""
        section, dot, name = key.partition(".")
        if not dot or not section or not name:
            raise ConfigError(f"{origin}: {key!r} is not of the form section.key", origin=origin)
        if section not in self.index.sections:
            hint = self.index.suggest_section(section)
            raise ConfigError(f"{origin}: unknown section [{section}]{hint}", origin=origin)
        self._check_key(section, name, origin)
        info = self.index.keys[key]
        try:
            value = parse_value(text, info.is_string)
        except ValueError as exc:
            raise ConfigError(
                f"{origin}: {key} = {text}: not a TOML value ({exc}); "
                f"allowed: {allowed_text(info.field)}",
                origin=origin,
                key=key,
                value=text,
                allowed=allowed_text(info.field),
            ) from None
        self.put(key, value, source)


def _apply_files(layers: _Layers, files: Iterable[Path | str]) -> None:
    for file in files:
        path = Path(file).expanduser()
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise ConfigError(
                f"{path}: cannot read config file: {reason}", origin=str(path)
            ) from None
        layers.apply_toml(text, f"file:{path.resolve()}")


def _apply_env(layers: _Layers, env: Mapping[str, str]) -> None:
    for name in sorted(env):
        if not name.startswith(ENV_PREFIX):
            continue
        rest = name[len(ENV_PREFIX) :]
        if ENV_SEPARATOR not in rest:
            _reject_single_underscore(layers.index, name, rest)
            continue
        section, _, key = rest.partition(ENV_SEPARATOR)
        layers.apply_text(
            f"{section.lower()}.{key.lower()}", env[name], f"env:{name}", f"environment {name}"
        )


def _reject_single_underscore(index: SchemaIndex, name: str, rest: str) -> None:
    """``OMNID_FRICTION_MU_MAX`` is a likely typo of ``OMNID_FRICTION__MU_MAX``: say so."""
    lowered = rest.lower()
    for key in index.keys:
        if key.replace(".", "_") == lowered:
            fixed = ENV_PREFIX + key.upper().replace(".", ENV_SEPARATOR)
            raise ConfigError(
                f"environment {name}: section and key are separated by two underscores; "
                f"did you mean {fixed}?",
                origin=f"environment {name}",
                key=key,
            )


def _apply_sets(layers: _Layers, sets: Iterable[str]) -> None:
    for item in sets:
        key, eq, text = item.partition("=")
        if not eq:
            raise ConfigError(
                f"--set {item!r}: expected section.key=VALUE (VALUE in TOML syntax)",
                origin="--set",
            )
        layers.apply_text(key.strip(), text.strip(), "--set", "--set")


def load_config(
    preset: str | None = DEFAULT_PRESET,
    files: Sequence[Path | str] = (),
    env: Mapping[str, str] | None = None,
    sets: Sequence[str] = (),
) -> Config:
    """Merge the layers, validate every registered dataclass once, return the :class:`Config`.

    ``preset=None`` skips the preset layer; ``env=None`` ignores the environment (pass
    ``os.environ`` to honour ``OMNID_SECTION__KEY`` variables).
    """
    layers = _Layers(schema_index())
    if preset is not None:
        layers.apply_toml(preset_text(preset), f"preset:{preset}")
    _apply_files(layers, files)
    if env is not None:
        _apply_env(layers, env)
    _apply_sets(layers, sets)
    return Config(preset, layers.index, layers.values, layers.sources, tuple(layers.team.values()))


class Config:
    """Merged, validated configuration: values, their sources, and the built dataclasses."""

    def __init__(
        self,
        preset: str | None,
        index: SchemaIndex,
        values: Mapping[str, Any],
        sources: Mapping[str, str],
        team: Sequence[TeamEntry] = (),
    ) -> None:
        self.preset = preset
        self.team = tuple(team)  #: the robots of ``[team]`` and ``--robot`` (omnid.config.team)
        self.index = index
        self._values = dict(values)
        self._sources = dict(sources)
        self._instances, self._robot = build_all(index, self._values, self._sources)

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def keys(self) -> list[str]:
        """Every config key, in registration order."""
        return list(self._values)

    def value(self, key: str) -> Any:
        """The merged value of ``section.key`` (KeyError for an unknown key)."""
        return self._values[key]

    def source(self, key: str) -> str:
        """Where the value of ``key`` came from: default, preset:NAME, file:/p, env:VAR or --set."""
        return self._sources[key]

    def build(self, cls: type[_T]) -> _T:
        """The validated instance of registered dataclass ``cls``."""
        try:
            return self._instances[cls]
        except KeyError:
            raise KeyError(f"{cls.__name__} is not registered in omnid/registry.py") from None

    def robot_params(self) -> RobotParams:
        """The physics ``RobotParams`` aggregating the physics sections."""
        if self._robot is None:
            raise KeyError("the registry lacks a physics section of omnid.physics.RobotParams")
        return self._robot

    def with_team(self, team: Sequence[TeamEntry]) -> Config:
        """This configuration with ``team`` as its robots (``omnid run --robot``)."""
        return Config(self.preset, self.index, self._values, self._sources, team)

    def override(self, values: Mapping[str, Any], source: str) -> Config:
        """A new validated Config with ``values`` (by full key) set, tagged ``source``."""
        merged = dict(self._values)
        sources = dict(self._sources)
        for key, value in values.items():
            if key not in self.index.keys:
                section, _, name = key.partition(".")
                raise ConfigError(
                    f"{source}: unknown key {key}{self.index.suggest_key(section, name)}",
                    origin=source,
                    key=key,
                )
            merged[key] = coerce(value, self.index.keys[key].default)
            sources[key] = source
        return Config(self.preset, self.index, merged, sources, self.team)
