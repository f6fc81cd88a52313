"""Declarative parameter fields: unit, doc and allowed range live next to the field.

Pure module (no I/O). Parameter dataclasses declare fields with :func:`param`; the config
loader, ``omnid config show`` and the example config all read the same metadata, and
:func:`check_fields` validates an instance once, at loading time.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from omnid.errors import ConfigurationError


class ParameterError(ConfigurationError):
    """A parameter value is not allowed; names the config key, the value and what is allowed.

    A :class:`~omnid.errors.ConfigurationError`, hence a ``ValueError``.
    """

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


def param(
    default: Any,
    *,
    unit: str = "",
    doc: str = "",
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Sequence[str] | Mapping[str, object] | None = None,
    length: int | None = None,
    per_wheel: bool = False,
) -> Any:
    """A dataclass field carrying its unit, documentation and allowed range.

    ``per_wheel`` fields take one number for all three wheels or a list of three (wheels 1, 2,
    3), each checked against the range.

    ``choices`` given as a mapping stays live: its keys at check time are the allowed values
    (a table such as :data:`omnid.profiles.PROFILES` that may gain rows).
    """
    meta = {
        "unit": unit,
        "doc": doc,
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "choices": (choices if isinstance(choices, Mapping) or choices is None else tuple(choices)),
        "length": length,
        "per_wheel": per_wheel,
    }
    return dataclasses.field(default=default, metadata=meta)


def allowed_text(meta: dataclasses.Field[Any]) -> str:
    """Human description of the allowed values of a field, e.g. ``a finite number > 0``."""
    m = meta.metadata
    if m.get("choices"):
        return "one of " + ", ".join(repr(c) for c in m["choices"])
    bounds = []
    for op, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if m.get(op) is not None:
            bounds.append(f"{sym} {m[op]:g}")
    kind = "a finite number"
    if m.get("per_wheel"):
        kind = "a finite number or a list of 3 (wheels 1, 2, 3)"
        if bounds:
            kind += ", each"
    elif m.get("length") is not None:
        kind = f"a list of {m['length']} finite numbers"
        if bounds:
            kind += ", each"
    elif isinstance(meta.default, bool):
        return "true or false"
    elif isinstance(meta.default, int):
        kind = "an integer"
    elif isinstance(meta.default, str):
        return "a string"
    return " ".join([kind, " and ".join(bounds)]).strip()


def _check_number(key: str, value: object, f: dataclasses.Field[Any], whole: object) -> None:
    m = f.metadata
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, whole, allowed_text(f))
    integer_field = isinstance(f.default, int) and not isinstance(f.default, bool)
    if integer_field and not isinstance(value, int):
        raise ParameterError(key, whole, allowed_text(f))
    if not math.isfinite(value):
        raise ParameterError(key, whole, allowed_text(f))
    if (
        (m.get("gt") is not None and not value > m["gt"])
        or (m.get("ge") is not None and not value >= m["ge"])
        or (m.get("lt") is not None and not value < m["lt"])
        or (m.get("le") is not None and not value <= m["le"])
    ):
        raise ParameterError(key, whole, allowed_text(f))


def check_fields(obj: object, section: str) -> None:
    """Validate every :func:`param` field of dataclass ``obj``; keys are ``section.field``."""
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        if "unit" not in f.metadata:
            continue
        key = f"{section}.{f.name}"
        value = getattr(obj, f.name)
        m = f.metadata
        if m.get("choices") is not None:
            if value not in m["choices"]:
                raise ParameterError(key, value, allowed_text(f))
        elif m.get("length") is not None or (
            m.get("per_wheel") and isinstance(value, (tuple, list))
        ):
            if not isinstance(value, (tuple, list)) or len(value) != (m.get("length") or 3):
                raise ParameterError(key, value, allowed_text(f))
            for item in value:
                _check_number(key, item, f, value)
        elif isinstance(f.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(key, value, allowed_text(f))
        elif isinstance(f.default, str):
            if not isinstance(value, str):
                raise ParameterError(key, value, allowed_text(f))
        else:
            _check_number(key, value, f, value)
