"""The keys a fit moves: names (shared or one wheel's), their bounds from the schema, the value
of a candidate robot, and which manoeuvre identifies each. Pure: no I/O."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from omnid.config.schema_index import SchemaIndex
from omnid.errors import UsageError
from omnid.physics.params import per_wheel
from omnid.physics.robot_params import RobotParams

DEFAULT_KEYS = (
    "motor.resistance_ohm",
    "motor.torque_constant_nm_per_a",
    "drivetrain.bearing_friction_nm",
    "drivetrain.viscous_friction_nm_s_per_rad",
    "friction.mu_max",
    "friction.slip_velocity_mps",
    "robot.mass_kg",
    "robot.inertia_kg_m2",
)
#: the search box around the preset: preset / 100 .. preset * 100 (within the schema's range)
SEARCH_FACTOR = 100.0

#: which manoeuvre identifies each parameter
HINTS = {
    "motor.resistance_ohm": "hard accelerations and braking: high current at low speed",
    "motor.torque_constant_nm_per_a": "accelerations of a known load; trades against mass "
    "and friction, so fit it with mass known (poses help)",
    "motor.back_emf_v_s_per_rad": "constant speeds at several levels (voltage against speed)",
    "drivetrain.bearing_friction_nm": "slow constant-speed runs in both directions",
    "drivetrain.viscous_friction_nm_s_per_rad": "constant-speed runs at several speeds",
    "friction.mu_max": "steps hard enough to spin the wheels (with poses)",
    "friction.slip_velocity_mps": "steps near the traction limit, with poses",
    "robot.mass_kg": "translation steps (vx, vy) with poses",
    "robot.normal_forces_n": "steps hard enough to spin the wheels, with poses",
    "robot.inertia_kg_m2": "rotation steps (omega) with poses",
}


def hint(key: str, default: str) -> str:
    """The manoeuvre that identifies ``key`` (a wheel's key: its wheel's)."""
    name, wheel = split_key(key)
    text = HINTS.get(name, default)
    return text if wheel is None else f"{text}, on wheel {wheel + 1}"


@dataclass(frozen=True)
class FitKey:
    """One fitted key: its preset value and its bounds (positive: fitted in log space)."""

    key: str
    ref: float
    lo: float
    hi: float
    unit: str
    doc: str


#: ``section.key[n]``: wheel ``n`` (1, 2, 3) of a per-wheel key; ``[*]`` stands for all three
WHEEL_KEY = re.compile(r"^(?P<key>[^\[\]]+)\[(?P<wheel>[1-3*])\]$")


def expand_keys(keys: Sequence[str]) -> list[str]:
    """``keys`` with every ``key[*]`` written out as ``key[1]``, ``key[2]``, ``key[3]``.

    >>> expand_keys(["robot.mass_kg", "motor.kt[*]"])
    ['robot.mass_kg', 'motor.kt[1]', 'motor.kt[2]', 'motor.kt[3]']
    """
    out: list[str] = []
    for key in keys:
        m = WHEEL_KEY.match(key)
        if m and m["wheel"] == "*":
            out += [f"{m['key']}[{n}]" for n in (1, 2, 3)]
        else:
            out.append(key)
    return out


def split_key(key: str) -> tuple[str, int | None]:
    """The config key and the wheel index (0..2, or None for the key itself).

    >>> split_key("motor.resistance_ohm[2]"), split_key("robot.mass_kg")
    (('motor.resistance_ohm', 1), ('robot.mass_kg', None))
    """
    m = WHEEL_KEY.match(key)
    if m is None:
        return key, None
    return m["key"], int(m["wheel"]) - 1


def apply_values(base: RobotParams, values: Mapping[str, float]) -> RobotParams:
    """``base`` with fitted ``values``; a wheel's value replaces that wheel's entry only."""
    changes: dict[str, object] = {}
    for key, value in values.items():
        name, wheel = split_key(key)
        if wheel is None:
            changes[name] = value
            continue
        section, _, field_name = name.partition(".")
        current = changes.get(name, getattr(getattr(base, section), field_name))
        three = list(per_wheel(current))  # type: ignore[arg-type]
        three[wheel] = value
        changes[name] = tuple(three)
    return base.replace(**changes) if changes else base


def fit_keys(index: SchemaIndex, base: RobotParams, keys: Sequence[str]) -> list[FitKey]:
    """The keys to fit with bounds from the schema; UsageError for a key that cannot be fitted."""
    out = []
    keys = expand_keys(keys)
    for key in keys:
        name, wheel = split_key(key)
        info = index.keys.get(name)
        section, _, field_name = name.partition(".")
        if info is None:
            raise UsageError(f"--fit: unknown key {name}{index.suggest_key(section, field_name)}")
        if not hasattr(base, section):
            raise UsageError(f"--fit {key}: not a physics parameter")
        m = info.field.metadata
        value = getattr(getattr(base, section), field_name)
        if wheel is not None:
            if not (m.get("per_wheel") or m.get("length") == 3):
                raise UsageError(f"--fit {key}: {name} has one value for the robot, not per wheel")
            if name in keys:
                raise UsageError(f"--fit: {name} and {key}: fit the shared value or each wheel's")
            value = per_wheel(value)[wheel]
        elif (m.get("per_wheel") or m.get("length") == 3) and isinstance(value, tuple):
            raise UsageError(
                f"--fit {key}: the configuration gives each wheel its own value {list(value)}; "
                f"fit {name}[*] (or one wheel, {name}[2])"
            )
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UsageError(f"--fit {key}: only scalar numbers can be fitted ({value!r})")
        if isinstance(value, int) or value <= 0:
            raise UsageError(f"--fit {key}: only positive real parameters are fitted ({value!r})")
        lo = max(float(m.get("gt") or m.get("ge") or 0.0), value / SEARCH_FACTOR)
        hi = min(float(m.get("le") or m.get("lt") or math.inf), value * SEARCH_FACTOR)
        if m.get("gt") is not None and lo <= float(m["gt"]):
            lo = float(m["gt"]) * (1 + 1e-9) + 1e-300
        out.append(FitKey(key, float(value), lo, hi, info.unit, info.doc))
    return out
