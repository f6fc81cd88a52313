"""TOML scalar/array values: parsing single values (``--set``, environment) and formatting them."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from typing import Any

_NO_DEFAULT = object()


def field_default(f: dataclasses.Field[Any]) -> Any:
    """The default value of a dataclass field (calling its default_factory), or a sentinel."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return _NO_DEFAULT


def has_default(f: dataclasses.Field[Any]) -> bool:
    """True when the field can be left out of the configuration."""
    return field_default(f) is not _NO_DEFAULT


def parse_value(text: str, string_field: bool) -> Any:
    """Parse ``text`` as one TOML value; raises ValueError with tomllib's reason.

    For string fields a text that is not a TOML string is taken literally, so that
    ``--set friction.model=atan`` and ``OMNID_BUS__CHANNEL=vcan0`` work without quotes.
    """
    try:
        parsed = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError as exc:
        if string_field:
            return text
        raise ValueError(re.sub(r"\s*\(at [^)]*\)$", "", str(exc))) from None
    if set(parsed) != {"v"}:
        if string_field:
            return text
        raise ValueError("more than one value")
    value = parsed["v"]
    if string_field and not isinstance(value, str):
        return text
    return value


def coerce(value: Any, default: Any) -> Any:
    """Adapt a TOML value to the field's Python type: arrays become tuples, ints become floats."""
    if isinstance(value, list):
        items = value
        if isinstance(default, float) or (
            isinstance(default, tuple) and default and isinstance(default[0], float)
        ):
            items = [_to_float(v) for v in value]
        return tuple(items)
    if isinstance(default, float) and not isinstance(default, bool):
        return _to_float(value)
    return value


def _to_float(value: Any) -> Any:
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def format_value(value: Any) -> str:
    """Format a Python value as TOML (the inverse of :func:`parse_value` for config values)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return json.dumps(str(value))


def jsonable(value: Any) -> Any:
    """A JSON-serialisable form of a config value (tuples become lists)."""
    if isinstance(value, (tuple, list)):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
