"""Straight-line decode/encode functions generated once per message (as dataclasses does).

For each compiled message, :func:`build_decoder` emits a function that unpacks the payload,
range-checks only the signals whose DBC range is narrower than their bits, scales, and fills the
frozen typed frame through its slot descriptors (about 3x cheaper than a frozen ``__init__``).
:func:`build_encoder` emits the inverse with saturation inlined. Pure module.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from typing import Any

from omnid.protocol.fields import Field
from omnid.protocol.frames import CanFrame, TypedFrame

_NEW = object.__new__


def frame_builder(cls: type) -> Callable[..., Any]:
    """A positional constructor for a frozen slots dataclass that skips its frozen __init__."""
    setters = [getattr(cls, name).__set__ for name in cls.__slots__]  # type: ignore[attr-defined]
    names = [f"v{i}" for i in range(len(setters))]
    body = "".join(f"    s{i}(o, v{i})\n" for i in range(len(setters)))
    src = f"def build({', '.join(names)}):\n    o = new(cls)\n{body}    return o\n"
    scope: dict[str, Any] = {"new": _NEW, "cls": cls}
    scope.update({f"s{i}": s for i, s in enumerate(setters)})
    exec(src, scope)  # noqa: S102 - generated from slot names only
    return scope["build"]


_CANFRAME = frame_builder(CanFrame)


def _scaled(f: Field, var: str) -> str:
    """Expression for the engineering value of raw ``var``."""
    if f.exact:
        return var
    if f.den != 1:
        expr = f"{var} / {f.den!r}" if f.num == 1 else f"{var} * {f.num!r} / {f.den!r}"
    elif f.num == 1 and not f.is_float_signal:
        expr = f"float({var})"
    else:
        expr = f"{var} * {f.num!r}"
    return f"({expr} + {f.o!r})" if f.o else expr


Arg = int | str | tuple["Arg", ...]


def _arg_expr(arg: Arg, fields: Sequence[Field]) -> str:
    if isinstance(arg, int):
        return _scaled(fields[arg], f"r{arg}")
    if isinstance(arg, tuple):
        return "(" + ", ".join(_arg_expr(a, fields) for a in arg) + ")"
    return arg


def build_decoder(
    read: Callable[[bytes], Sequence[Any]],
    fields: Sequence[Field],
    args: Sequence[Arg],
    cls: type,
    reject: object,
) -> Callable[[bytes], Any]:
    """``decode(data)`` for one message (DLC already checked). ``args`` gives each typed-frame
    slot, in order, as a field index (int), a Python literal (str) or a tuple of those."""
    raws = [f"r{i}" for i in range(len(fields))]
    lines = ["def decode(data):"]
    lines.append(
        f"    {', '.join(raws)}{',' if len(raws) == 1 else ''} = read(data)"
        if raws
        else "    read(data)"
    )
    checks = [
        f"r{i} < {f.raw_lo!r} or r{i} > {f.raw_hi!r}"
        for i, f in enumerate(fields)
        if f.raw_lo > f.bit_lo or f.raw_hi < f.bit_hi
    ]
    if checks:
        lines.append(f"    if {' or '.join(checks)}:\n        return reject")
    values = [_arg_expr(a, fields) for a in args]
    lines.append(f"    return build({', '.join(values)})")
    scope: dict[str, Any] = {
        "read": read,
        "reject": reject,
        "build": frame_builder(cls),
        "inf": math.inf,
    }
    exec("\n".join(lines) + "\n", scope)  # noqa: S102 - generated from compiled numbers only
    return scope["decode"]


def _raw_expr(f: Field, i: int, value: str) -> list[str]:
    """Lines computing raw ``w{i}`` from engineering ``value`` (numbers only: else TypeError)."""
    w = f"w{i}"
    if f.is_float_signal:
        return [f"    {w} = fields[{i}].to_raw({value})"]
    if f.is_int and f.wraps:
        lo, span = int(f.raw_lo), int(f.raw_hi) - int(f.raw_lo) + 1
        return [f"    {w} = ({value}.__index__() - {lo}) % {span} + {lo}"]
    x = (
        value
        if f.exact
        else (
            f"({value} - {f.o!r}) * {f.den!r} / {f.num!r}"
            if f.o
            else f"{value} * {f.den!r} / {f.num!r}"
        )
    )
    return [
        f"    x = {x}",
        f"    {w} = {int(f.raw_hi)} if x >= {f.raw_hi!r} else {int(f.raw_lo)} if x <= "
        f"{f.raw_lo!r} else round(x) if x == x else 0",
    ]


def build_encoder(
    write: Callable[[Sequence[Any]], bytes],
    fields: Sequence[Field],
    getters: Sequence[str],
    frame_id: int,
    is_extended: bool,
    slow: Callable[[TypedFrame], CanFrame],
) -> Callable[[TypedFrame], CanFrame]:
    """``encode(frame)`` for one message; ``getters`` are expressions on ``frame`` per field.
    Values that are not plain numbers (None, NaN ints, strings) fall back to ``slow``."""
    lines = ["def encode(frame):", "    try:", "        pass"]
    for i, (f, get) in enumerate(zip(fields, getters, strict=True)):
        lines += ["    " + line for line in _raw_expr(f, i, get)]
    ws = ", ".join(f"w{i}" for i in range(len(fields)))
    lines += [
        f"        data = write(({ws}{',' if len(fields) == 1 else ''}))",
        "    except (TypeError, AttributeError, ValueError, OverflowError, struct_error):",
        "        return slow(frame)",
        f"    return canframe({frame_id}, data, {is_extended}, False, False, False)",
    ]
    scope: dict[str, Any] = {
        "write": write,
        "fields": fields,
        "slow": slow,
        "canframe": _CANFRAME,
        "struct_error": struct.error,
    }
    exec("\n".join(lines) + "\n", scope)  # noqa: S102 - generated from compiled numbers only
    return scope["encode"]
