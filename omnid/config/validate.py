"""Build the registered dataclasses from merged values and validate them once."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from omnid.config.errors import ConfigError, describe_origin
from omnid.config.schema_index import SchemaIndex
from omnid.config.values import format_value
from omnid.physics import RobotParams
from omnid.schema import ParameterError, check_fields


def _error(exc: ParameterError, sources: Mapping[str, str], fallback: str) -> ConfigError:
    """A ConfigError naming the origin of the offending key (its file, variable or flag)."""
    source = sources.get(exc.key, fallback)
    origin = describe_origin(source)
    try:
        shown = format_value(exc.value)
    except Exception:  # noqa: BLE001 - any value must render in an error message
        shown = repr(exc.value)
    message = f"{origin}: {exc.key} = {shown}: {exc.allowed}"
    return ConfigError(message, origin=origin, key=exc.key, value=exc.value, allowed=exc.allowed)


def _build_one(
    section: str, cls: type, values: Mapping[str, Any], sources: Mapping[str, str]
) -> Any:
    kwargs = {f.name: values[f"{section}.{f.name}"] for f in dataclasses.fields(cls) if f.init}
    fallback = next((sources[f"{section}.{k}"] for k in kwargs), "default")
    try:
        instance = cls(**kwargs)
        check_fields(instance, section)
        validate = getattr(instance, "validate", None)
        if callable(validate):
            validate()
    except ParameterError as exc:
        raise _error(exc, sources, fallback) from None
    except (TypeError, ValueError) as exc:
        # A validate() that trips over a wrong type still must not crash the program.
        raise ConfigError(f"[{section}] ({cls.__name__}): {exc}", key=section) from None
    return instance


def _build_robot(
    instances: Mapping[type, Any], index: SchemaIndex, sources: Mapping[str, str]
) -> RobotParams | None:
    """Aggregate the physics sections into ``RobotParams`` and run its cross-section checks;
    None when the registry lacks a physics section (a test registry)."""
    template = RobotParams()
    parts: dict[str, Any] = {}
    for f in dataclasses.fields(RobotParams):
        cls = type(getattr(template, f.name))
        if cls not in instances or index.section_of(cls) != f.name:
            return None
        parts[f.name] = instances[cls]
    try:
        robot = RobotParams(**parts)
        robot.validate()
    except ParameterError as exc:
        raise _error(exc, sources, "default") from None
    return robot


def build_all(
    index: SchemaIndex, values: Mapping[str, Any], sources: Mapping[str, str]
) -> tuple[dict[type, Any], RobotParams | None]:
    """Every registered dataclass built and validated, plus RobotParams (None without physics)."""
    instances = {cls: _build_one(section, cls, values, sources) for section, cls in index.classes}
    return instances, _build_robot(instances, index, sources)
