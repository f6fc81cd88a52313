"""Sweep grids: ``--set key=START:STOP:COUNT`` axes and their Cartesian product (pure)."""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*([^=\s]+)\s*=\s*({_NUM})\s*:\s*({_NUM})\s*:\s*(\d+)\s*$")
MAX_VARIANTS = 1_000_000


@dataclass(frozen=True)
class Axis:
    """One varied key and its values, in order."""

    key: str
    values: tuple[Any, ...]


def parse_axis(text: str) -> Axis | None:
    """``key=START:STOP:COUNT`` -> Axis of COUNT evenly spaced values; None if not a range."""
    match = _RANGE.match(text)
    if match is None:
        return None
    key, start, stop, count = (
        match.group(1),
        float(match.group(2)),
        float(match.group(3)),
        int(match.group(4)),
    )
    if count < 1:
        raise ValueError(f"--set {text.strip()}: COUNT must be >= 1")
    if count == 1 and start != stop:
        raise ValueError(f"--set {text.strip()}: COUNT 1 needs START == STOP")
    return Axis(key, tuple(float(v) for v in np.linspace(start, stop, count)))


def split_sets(sets: Sequence[str]) -> tuple[list[Axis], list[str]]:
    """Separate range items (sweep axes) from ordinary ``--set key=VALUE`` overrides."""
    axes: list[Axis] = []
    fixed: list[str] = []
    for item in sets:
        axis = parse_axis(item)
        if axis is None:
            fixed.append(item)
        elif any(a.key == axis.key for a in axes):
            raise ValueError(f"--set {axis.key}: varied twice")
        else:
            axes.append(axis)
    return axes, fixed


def typed_axis(axis: Axis, default: Any) -> Axis:
    """Values converted to the field's type: integers for int fields (ValueError if not whole)."""
    if isinstance(default, (bool, str, tuple, list)):
        raise ValueError(f"--set {axis.key}: only numeric keys can be swept")
    if isinstance(default, int):
        if any(v != round(v) for v in axis.values):
            raise ValueError(f"--set {axis.key}: an integer key needs whole-number grid values")
        return Axis(axis.key, tuple(int(round(v)) for v in axis.values))
    return axis


def grid(axes: Sequence[Axis]) -> list[dict[str, Any]]:
    """Every combination of the axes' values; the first axis varies slowest."""
    total = 1
    for axis in axes:
        total *= len(axis.values)
    if total > MAX_VARIANTS:
        raise ValueError(f"the grid has {total} variants; at most {MAX_VARIANTS} are allowed")
    keys = [a.key for a in axes]
    return [
        dict(zip(keys, combo, strict=True))
        for combo in itertools.product(*(a.values for a in axes))
    ]
