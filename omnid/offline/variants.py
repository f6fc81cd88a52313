"""Sweep plans: the variants of a sweep (a full grid or seeded samples), checked once per axis.

A plan never holds one configuration per variant. Its values are computed by index (a grid)
or kept as one (N, K) table (samples); :meth:`SweepPlan.values` gives any slice, and
:func:`chunk_params` turns a slice into ``RobotParams`` on the machine that runs it.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from omnid.config.values import format_value
from omnid.offline.grid import MAX_VARIANTS, Axis
from omnid.schema import ParameterError

#: sections whose validity depends on each other (the computed loads use the chassis and the
#: wheel geometry): their varied keys are checked together, every other section on its own
COUPLED_SECTIONS: tuple[frozenset[str], ...] = (frozenset({"robot", "wheels"}),)
SAMPLERS = ("lhs", "random")
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_SPAN = re.compile(rf"^\s*([^=\s]+)\s*=\s*({_NUM})\s*:\s*({_NUM})\s*$")


@dataclass(frozen=True)
class Sampler:
    """``--sample KIND:N``: ``lhs`` (Latin hypercube) or ``random`` (uniform), N variants."""

    kind: str
    count: int


def parse_sampler(text: str) -> Sampler:
    """``lhs:N`` / ``random:N`` -> Sampler; ValueError naming the problem."""
    kind, _, count = text.partition(":")
    if kind not in SAMPLERS or not count.strip().isdigit():
        raise ValueError(f"--sample {text!r}: expected lhs:N or random:N")
    n = int(count)
    if not 1 <= n <= MAX_VARIANTS:
        raise ValueError(f"--sample {text!r}: N must be 1..{MAX_VARIANTS}")
    return Sampler(kind, n)


def parse_span(text: str) -> Axis | None:
    """``key=START:STOP`` -> Axis with the two bounds (a sampled range); None if not one."""
    match = _SPAN.match(text)
    if match is None:
        return None
    lo, hi = float(match.group(2)), float(match.group(3))
    if not lo <= hi:
        raise ValueError(f"--set {text.strip()}: START must be <= STOP")
    return Axis(match.group(1), (lo, hi))


@dataclass(frozen=True)
class SweepPlan:
    """The varied keys and their values: ``grid`` axes, or a ``table`` (N, K) of samples."""

    keys: tuple[str, ...]
    integer: tuple[bool, ...]
    grid: tuple[Axis, ...] = ()
    table: np.ndarray | None = None
    #: sampled plans: the (START, STOP) span of each key
    box: tuple[Axis, ...] = ()

    def __len__(self) -> int:
        if self.table is not None:
            return int(self.table.shape[0])
        return int(np.prod([len(a.values) for a in self.grid], dtype=np.int64))

    def values(self, start: int, stop: int) -> np.ndarray:
        """Values of variants ``start..stop-1``, (n, K), in CSV order (first axis slowest)."""
        if self.table is not None:
            return self.table[start:stop]
        shape = tuple(len(a.values) for a in self.grid)
        index = np.unravel_index(np.arange(start, stop), shape)
        return np.column_stack(
            [np.asarray(a.values, dtype=float)[i] for a, i in zip(self.grid, index, strict=True)]
        )


def grid_plan(axes: Sequence[Axis], integer: Sequence[bool]) -> SweepPlan:
    """The full grid of ``axes`` (already typed); ValueError past MAX_VARIANTS."""
    plan = SweepPlan(tuple(a.key for a in axes), tuple(integer), grid=tuple(axes))
    if len(plan) > MAX_VARIANTS:
        raise ValueError(f"the grid has {len(plan)} variants; at most {MAX_VARIANTS} are allowed")
    return plan


def sampled_plan(
    spans: Sequence[Axis], integer: Sequence[bool], sampler: Sampler, seed: int
) -> SweepPlan:
    """``sampler.count`` points in the box of ``spans`` (seeded; integer keys rounded)."""
    rng = np.random.default_rng(seed)
    n, k = sampler.count, len(spans)
    if sampler.kind == "lhs":  # one point in each of n strata per key, strata paired at random
        unit = (np.stack([rng.permutation(n) for _ in range(k)], axis=1) + rng.random((n, k))) / n
    else:
        unit = rng.random((n, k))
    lo = np.array([s.values[0] for s in spans])
    hi = np.array([s.values[-1] for s in spans])
    table = lo + unit * (hi - lo)
    for j, whole in enumerate(integer):
        if whole:
            table[:, j] = np.round(table[:, j])
    return SweepPlan(tuple(s.key for s in spans), tuple(integer), table=table, box=tuple(spans))


def _replace(base: Any, keys: Sequence[str], integer: Sequence[bool], row: Sequence[float]) -> Any:
    changes = {
        k: (int(round(v)) if whole else float(v))
        for k, whole, v in zip(keys, integer, row, strict=True)
    }
    return base.replace(**changes)


def check_plan(base: Any, plan: SweepPlan) -> None:
    """Validate the varied keys once per axis value, not per variant.

    Keys of one section (or of coupled sections) are checked in every combination of their
    values, since a section's checks may span its keys; sections are independent of each
    other, so every variant is then valid. Sampled ranges are checked at the corners of
    their box. ValueError ``sweep: key = value: allowed`` on the first bad value.
    """
    groups: dict[str, list[int]] = {}
    for j, key in enumerate(plan.keys):
        section = key.partition(".")[0]
        group = next((min(c) for c in COUPLED_SECTIONS if section in c), section)
        groups.setdefault(group, []).append(j)
    axes = plan.grid or plan.box
    for members in groups.values():
        keys = [plan.keys[j] for j in members]
        whole = [plan.integer[j] for j in members]
        for combo in itertools.product(*(axes[j].values for j in members)):
            try:
                _replace(base, keys, whole, combo).validate()
            except ParameterError as exc:
                shown = format_value(exc.value)
                raise ValueError(f"sweep: {exc.key} = {shown}: {exc.allowed}") from None


def chunk_params(
    base: Any, keys: Sequence[str], integer: Sequence[bool], values: np.ndarray
) -> list[Any]:
    """``RobotParams`` of the variants whose values are the rows of ``values`` (n, K).

    Equal to ``base.replace(...)`` per row; each section object is built once per distinct
    value tuple of its keys (a grid axis repeats its values), so a chunk costs one
    ``dataclasses.replace`` of the whole per variant.
    """
    sections: dict[str, list[int]] = {}
    for j, key in enumerate(keys):
        sections.setdefault(key.partition(".")[0], []).append(j)
    built: dict[tuple[str, tuple[float | int, ...]], Any] = {}
    out = []
    for row in values.tolist():
        parts = {}
        for section, members in sections.items():
            typed = tuple(int(round(row[j])) if integer[j] else float(row[j]) for j in members)
            part = built.get((section, typed))
            if part is None:
                names = {keys[j].partition(".")[2]: v for j, v in zip(members, typed, strict=True)}
                part = dataclasses.replace(getattr(base, section), **names)
                built[(section, typed)] = part
            parts[section] = part
        out.append(dataclasses.replace(base, **parts))
    return out
